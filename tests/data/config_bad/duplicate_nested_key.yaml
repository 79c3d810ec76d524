# duplicate inside a section
avatar:
  damping: [80, 80, 80, 4, 4, 4]
  damping: [90, 90, 90, 4, 4, 4]

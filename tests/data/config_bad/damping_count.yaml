# five entries
avatar:
  damping: [80, 80, 80, 4, 4]

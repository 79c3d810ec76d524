# a zero on the diagonal
avatar:
  damping: [80, 80, 80, 0, 4, 4]

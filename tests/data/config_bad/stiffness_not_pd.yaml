# negative diagonal
avatar:
  stiffness: [1000, 1000, -5, 60, 60, 60]

# symmetric but indefinite (eigenvalues 3 and -1)
avatar:
  stiffness: [1, 2, 0, 0, 0, 0,
              2, 1, 0, 0, 0, 0,
              0, 0, 1, 0, 0, 0,
              0, 0, 0, 1, 0, 0,
              0, 0, 0, 0, 1, 0,
              0, 0, 0, 0, 0, 1]

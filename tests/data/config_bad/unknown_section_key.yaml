# typo inside a section
avatar:
  stifness: [1000, 1000, 1000, 60, 60, 60]

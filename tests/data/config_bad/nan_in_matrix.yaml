# NaN inside a list
avatar:
  stiffness: [1000, .NaN, 1000, 60, 60, 60]

# finger spread beyond its upper limit
tracker:
  avatar_right:
    closed_rad: [0.6, 0.9, 1.0, 0.6, 1.0, 0.6, 0.8, 0.8, 0.9]

# the SIH hand has 5 channels
tracker:
  avatar_left:
    open_rad: [0, 0, 0, 0]

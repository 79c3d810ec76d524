# a channel without its current limit
hands:
  avatar_left:
    channels:
      - {name: grip, glove: {index_1: 1.0}, max_rad: 1.0, rate_rad_s: 1.0}

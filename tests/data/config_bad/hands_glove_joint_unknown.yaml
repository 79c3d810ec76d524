# glove joints are numbered 0..3
hands:
  avatar_left:
    channels:
      - {name: grip, glove: {index_4: 1.0}, max_rad: 1.0, rate_rad_s: 1.0, current_limit_mA: 500}

# YAML NaN
avatar:
  init_duration_s: .nan

# reload ramp too long
reload:
  ramp_s: 100

# the gate's end force below its start
avatar:
  feedforward_fade_start_N: 5
  feedforward_fade_end_N: 3

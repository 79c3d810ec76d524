# does not fit a double
operator:
  feedback_gain: 1e999

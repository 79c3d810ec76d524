# a word for a number
operator:
  feedback_gain: high

# a list for a number
operator:
  feedback_gain: [2]

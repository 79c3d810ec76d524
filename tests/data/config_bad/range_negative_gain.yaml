# negative gain
operator:
  feedback_gain: -1

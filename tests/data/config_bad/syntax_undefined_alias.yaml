# alias without anchor
operator:
  feedback_gain: *gain

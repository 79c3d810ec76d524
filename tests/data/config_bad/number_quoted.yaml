# quoted: a string, not a number
operator:
  feedback_gain: "2.0"

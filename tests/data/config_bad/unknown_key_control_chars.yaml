# an unknown key ending in a newline: escaped in the message
operator:
  "feedback_gain\n": 2

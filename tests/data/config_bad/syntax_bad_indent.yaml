# a key indented less than its siblings
operator:
  feedback_gain: 2.0
 feedback_timeout_ms: 100

# YAML infinity
operator:
  feedback_gain: .inf

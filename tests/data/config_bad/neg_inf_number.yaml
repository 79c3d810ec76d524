# YAML minus infinity
realtime:
  period_us: -.inf

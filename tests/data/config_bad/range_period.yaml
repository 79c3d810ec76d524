# period too short
realtime:
  period_us: 10

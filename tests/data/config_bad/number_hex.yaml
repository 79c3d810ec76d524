# hex is not accepted
realtime:
  period_us: 0x3e8

# SCHED_FIFO priority out of range
realtime:
  sim: {priority: 120}

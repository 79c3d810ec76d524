# a list instead of a map
- clock
- realtime

# double-quoted string never closed (no newline at the end: with one, yaml-cpp 0.7 accepts it)
instance: "abc
clock: realtime
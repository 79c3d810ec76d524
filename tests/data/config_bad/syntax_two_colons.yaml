# a: b: c on one line
clock: realtime: lockstep

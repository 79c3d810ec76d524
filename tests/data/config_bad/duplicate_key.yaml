# yaml-cpp keeps both; we refuse
clock: realtime
seed: 3
clock: lockstep

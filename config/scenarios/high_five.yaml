# Safety stop (issue 3; tests/system/test_safety_stop.cpp, which removes the table and adds the
# obstacle through avatar_world.obstacles: a rigid block under the right avatar hand, its top 0.08 m
# below the start height of the palm centre, i.e. about 1 cm below the hand's lowest point at the
# start pose; with the shipped table the slap would end on the table top instead). The hands rest 3.5 s (the avatar's 3 s initialisation fade); the right hand lifts
# 0.10 m, then slaps down 0.22 m in 0.65 s (a palm-down "high five", peak 0.63 m/s; faster slaps
# trip the velocity threshold of the avatar's wrist already in free space): the avatar hand meets
# the block at full speed half way down and the goal goes on 0.1 m into it, so the contact force
# exceeds avatar.safety.force_N. The operator then takes the hand back up and keeps it there while
# the stop is acknowledged (the test sends `telemandctl ack`) or restarts by itself
# (avatar.safety.auto_restart_s); the avatar re-initialises (3 s fade) and the hand moves forward
# and sideways so that tracking can be checked.
name: high_five
duration_s: 16.0
hands:
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 3.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 5.0, xyz_m: [0.0, 0.0, 0.10]}     # raise the hand
      - {t_s: 5.5, xyz_m: [0.0, 0.0, 0.10]}
      - {t_s: 6.15, xyz_m: [0.0, 0.0, -0.12]}   # the slap
      - {t_s: 6.5, xyz_m: [0.0, 0.0, -0.12]}
      - {t_s: 7.3, xyz_m: [0.0, 0.0, 0.10]}     # back up, and wait
      - {t_s: 12.0, xyz_m: [0.0, 0.0, 0.10]}
      - {t_s: 14.0, xyz_m: [0.10, -0.08, 0.10]}  # tracking again
      - {t_s: 16.0, xyz_m: [0.10, -0.08, 0.10]}

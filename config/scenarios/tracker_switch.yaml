# Mode switches during motion (tests/system/test_tracker_mode.cpp, docs/modes.md): the right
# operator hand rests 3.5 s, reaches 0.20 m forward (6 s), moves 0.15 m outward (8 s), comes back
# (10 s) and reaches forward again by 0.15 m (12.5 s). The test switches exo-ff -> tracker at 5.0 s
# (mid-reach) and back to exo-ff at 11.0 s (mid-reach again). The right tracker: clutch from 8.5 s
# (after the 3 s re-initialisation fade), 0.10 m up over 8.5-10.5 s, so that at 11.0 s the avatar
# hand is about 0.13 m from the operator's hand pose.
name: tracker_switch
duration_s: 14.5
hands:
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0]}
      - {t_s: 3.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 6.0, xyz_m: [0.20, 0.0, 0.0]}
      - {t_s: 8.0, xyz_m: [0.20, -0.15, 0.0]}
      - {t_s: 10.0, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 12.5, xyz_m: [0.15, 0.0, 0.0]}
trackers:
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0, 0, 0]}
      - {t_s: 8.5, clutch: true}
      - {t_s: 10.5, xyz_m: [0, 0, 0.10]}

# Limit avoidance (issue 3; tests/system/test_limit_avoidance.cpp). After 3.5 s of rest (the
# avatar's 3 s initialisation fade) the virtual human twists the left handle +1.5 rad (86 deg)
# about the common x axis, i.e. about the palm's approach axis (pitched 15 deg down): a twist of
# the flange that joint 7 makes. Operator joint 7 starts 31 deg below its upper URDF limit, the
# avatar's joint 7 33 deg: the scripted target lies far beyond what the wrist can reach without
# crossing the limit, so the human (20 Nm/rad, torque limit 8 Nm) ends up twisting with all its
# strength against the limit avoidance; the teleoperated avatar wrist follows toward its own limit.
# The twist is held for 2 s (quasi-static), released, and then both hands wave fast: yaw strokes
# of 0.8 rad in 0.3 s about the vertical (minimum-jerk peak target rate 5 rad/s, more than the
# joint velocity limits allow the hand), then back to the start pose.
name: limit_push
duration_s: 13.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0, 0, 0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 3.5, rpy_rad: [0, 0, 0]}
      - {t_s: 6.0, rpy_rad: [1.5, 0, 0]}     # twist toward joint 7's upper limit
      - {t_s: 8.0, rpy_rad: [1.5, 0, 0]}     # keep twisting
      - {t_s: 9.5, rpy_rad: [0, 0, 0]}
      - {t_s: 9.8, rpy_rad: [0, 0, 0.4]}     # fast waves
      - {t_s: 10.1, rpy_rad: [0, 0, -0.4]}
      - {t_s: 10.4, rpy_rad: [0, 0, 0.4]}
      - {t_s: 10.7, rpy_rad: [0, 0, -0.4]}
      - {t_s: 11.0, rpy_rad: [0, 0, 0.4]}
      - {t_s: 11.3, rpy_rad: [0, 0, -0.4]}
      - {t_s: 11.6, rpy_rad: [0, 0, 0]}
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0, 0, 0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 9.5, rpy_rad: [0, 0, 0]}
      - {t_s: 9.8, rpy_rad: [0, 0, -0.4]}    # mirrored waves
      - {t_s: 10.1, rpy_rad: [0, 0, 0.4]}
      - {t_s: 10.4, rpy_rad: [0, 0, -0.4]}
      - {t_s: 10.7, rpy_rad: [0, 0, 0.4]}
      - {t_s: 11.0, rpy_rad: [0, 0, -0.4]}
      - {t_s: 11.3, rpy_rad: [0, 0, 0.4]}
      - {t_s: 11.6, rpy_rad: [0, 0, 0]}

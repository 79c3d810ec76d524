# Predictive avatar model under a motion-execution delay (issue 3; tests/system/
# test_predictive_model.cpp sets emulation.command_delay_ms = 200, the paper's evaluation delay).
# The hands rest 3.5 s (the avatar starts its 3 s initialisation fade when the first command
# arrives, 0.2 s late), then move smoothly through a non-repeating path in all three directions
# (speeds up to about 0.15 m/s), so that the time shift between two joint trajectories is
# unambiguous, and return to the start pose.
name: predictive_delay
duration_s: 13.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 3.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 5.5, xyz_m: [0.15, 0.0, 0.0]}
      - {t_s: 7.0, xyz_m: [0.12, 0.10, -0.06]}
      - {t_s: 8.5, xyz_m: [0.0, 0.06, 0.04]}
      - {t_s: 10.0, xyz_m: [0.06, -0.08, -0.03], rpy_rad: [0.0, 0.2, 0.0]}
      - {t_s: 12.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0]}
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 3.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 5.5, xyz_m: [0.15, 0.0, 0.0]}
      - {t_s: 7.0, xyz_m: [0.12, -0.10, -0.06]}
      - {t_s: 8.5, xyz_m: [0.0, -0.06, 0.04]}
      - {t_s: 10.0, xyz_m: [0.06, 0.08, -0.03], rpy_rad: [0.0, 0.2, 0.0]}
      - {t_s: 12.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0]}

# tests/plugins/test_sim_ode_hands.cpp: the left operator hand closes (grip 0 -> 1 in 2 s) and
# opens again (1 -> 0 in 2 s), at rest. Minimum-jerk blends (docs/scenarios.md).
name: grip_ramp
duration_s: 6.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0, 0, 0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 2.0, grip: 1.0}
      - {t_s: 4.0, grip: 0.0}

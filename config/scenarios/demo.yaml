# Looping demo (docs/scenarios.md): both hands reach 20 cm forward and close the hand, sweep
# sideways, come back, then go down so that the avatar hands press onto the table for a few
# seconds, come up and rest. Starts and ends at the start pose, so the loop is seamless.
name: demo
duration_s: 24.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 1.0}
      - {t_s: 3.0, xyz_m: [0.20, 0.0, 0.0], grip: 0.8}
      - {t_s: 5.0, xyz_m: [0.20, 0.12, 0.05], rpy_rad: [0, 0, 0.3]}
      - {t_s: 7.0, xyz_m: [0.10, -0.02, 0.0], rpy_rad: [0, 0, -0.2]}
      - {t_s: 9.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 11.5, xyz_m: [0.05, 0.0, -0.15]}
      - {t_s: 15.0, xyz_m: [0.05, 0.0, -0.15]}
      - {t_s: 17.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 20.0, xyz_m: [0.0, 0.05, 0.04], grip: 0.5}
      - {t_s: 22.5, xyz_m: [0.0, 0.0, 0.0], grip: 0.0}
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 1.0}
      - {t_s: 3.0, xyz_m: [0.20, 0.0, 0.0], grip: 0.8}
      - {t_s: 5.0, xyz_m: [0.20, -0.12, 0.05], rpy_rad: [0, 0, -0.3]}
      - {t_s: 7.0, xyz_m: [0.10, 0.02, 0.0], rpy_rad: [0, 0, 0.2]}
      - {t_s: 9.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 11.5, xyz_m: [0.05, 0.0, -0.15]}
      - {t_s: 15.0, xyz_m: [0.05, 0.0, -0.15]}
      - {t_s: 17.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 20.0, xyz_m: [0.0, -0.05, 0.04], grip: 0.5}
      - {t_s: 22.5, xyz_m: [0.0, 0.0, 0.0], grip: 0.0}

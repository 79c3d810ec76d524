# System test scenario (docs/scenarios.md): the hands rest for 3.5 s while the avatar arms go
# through their 3 s initialisation fade, then both operator hands reach 0.20 m forward, move 0.15 m
# sideways (outward: left hand +y, right hand -y, away from the objects between the hands), come
# back to the start pose, then press 0.15 m below the start height. The avatar palms start about
# 0.11 m above the table (sim_ode default), so the avatar hands touch the table and press on it;
# the press is held for 3 s, then the hands come back up to the start pose.
name: reach_press
duration_s: 18.5
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 3.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 6.0, xyz_m: [0.20, 0.0, 0.0]}
      - {t_s: 8.0, xyz_m: [0.20, 0.15, 0.0]}
      - {t_s: 10.0, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 12.0, xyz_m: [0.0, 0.0, -0.15]}
      - {t_s: 15.0, xyz_m: [0.0, 0.0, -0.15]}
      - {t_s: 17.0, xyz_m: [0.0, 0.0, 0.0]}
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 3.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 6.0, xyz_m: [0.20, 0.0, 0.0]}
      - {t_s: 8.0, xyz_m: [0.20, -0.15, 0.0]}
      - {t_s: 10.0, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 12.0, xyz_m: [0.0, 0.0, -0.15]}
      - {t_s: 15.0, xyz_m: [0.0, 0.0, -0.15]}
      - {t_s: 17.0, xyz_m: [0.0, 0.0, 0.0]}

# Link loss (docs/scenarios.md): the hands move slowly forward and back while the
# operator->avatar commands stop for 1 s (both sides) at t = 5 s. The avatar must hold its pose
# after 100 ms without commands and re-initialise (3 s fade) when commands return.
name: link_loss
duration_s: 12.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 4.0, xyz_m: [0.15, 0.0, 0.0]}
      - {t_s: 8.0, xyz_m: [0.0, 0.0, 0.0]}
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 4.0, xyz_m: [0.15, 0.0, 0.0]}
      - {t_s: 8.0, xyz_m: [0.0, 0.0, 0.0]}
events:
  - {type: link_drop, start_s: 5.0, duration_s: 1.0}

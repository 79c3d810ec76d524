# Grasp scenario (tests/system/test_grasp.cpp, docs/hands.md "Wiring"): both operator hands rest at
# their start pose; the avatar arms go through their 3 s initialisation fade; from 4 s the right
# operator hand closes (grip 0 -> 1 over 2 s) and stays closed until the end; the left stays open.
# The bar the right avatar hand closes on is a fixed obstacle the test places in front of the right
# palm under the index finger (backend.options avatar_world.obstacles, computed from the palm pose
# at q_initial): a free 0.3 kg bar slides and rolls under curling fingers and its currents fluctuate
# (docs/sim_ode.md, "Known limitation"); an immovable one gives the stall current steadily.
name: grasp_bar
duration_s: 9.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 9.0, xyz_m: [0.0, 0.0, 0.0], grip: 0.0}
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 4.0, xyz_m: [0.0, 0.0, 0.0], grip: 0.0}
      - {t_s: 6.0, xyz_m: [0.0, 0.0, 0.0], grip: 1.0}
      - {t_s: 9.0, xyz_m: [0.0, 0.0, 0.0], grip: 1.0}

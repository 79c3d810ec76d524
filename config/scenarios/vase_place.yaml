# Oscillation observer (issue 3; tests/system/test_observer_vase.cpp, which enables the held vase,
# avatar_world.held_object, on the left avatar hand; the default table top then lies 2 cm below the
# vase's bottom at the start pose). After 3.5 s of rest (the avatar's 3 s initialisation fade) the
# left hand goes down 0.10 m in 0.3 s (peak 0.6 m/s): the vase hits the table hard, and the scripted
# hand target stays 8 cm below the contact, so the operator keeps pressing the vase down while the
# force feedback pushes back.
name: vase_place
duration_s: 8.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 3.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 3.8, xyz_m: [0.0, 0.0, -0.10]}
      - {t_s: 8.0, xyz_m: [0.0, 0.0, -0.10]}

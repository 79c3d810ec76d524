# Tracker mode system test (tests/system/test_tracker_mode.cpp, docs/modes.md): the daemon starts in
# tracker mode; the operator hands hold their start pose (no `hands`), the right tracker scripts
# the clutch and the button. Avatar: 3 s initialisation fade to where its hand is, then
#   4.0 s clutch pressed; 4.0-6.0 s the tracker moves (+0.10, +0.05, -0.04) m and turns 0.2 rad
#         about the common z axis: the avatar hand follows, from its pose at the press
#   7.5 s clutch released; 7.5-9.5 s the tracker goes back to its start (re-grip): the avatar holds
#  10.0 s clutch pressed again; 10.0-12.0 s the tracker moves (0, -0.08, +0.05) m: the avatar hand
#         follows from its pose at the second press
#  13.0 s button (toggles the hand closed), 14.5 s button again (open)
name: tracker_clutch
duration_s: 16.0
trackers:
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0, 0, 0], rpy_rad: [0, 0, 0]}
      - {t_s: 4.0, clutch: true}
      - {t_s: 6.0, xyz_m: [0.10, 0.05, -0.04], rpy_rad: [0, 0, 0.2]}
      - {t_s: 7.5, clutch: false}
      - {t_s: 9.5, xyz_m: [0, 0, 0], rpy_rad: [0, 0, 0]}
      - {t_s: 10.0, clutch: true}
      - {t_s: 12.0, xyz_m: [0, -0.08, 0.05]}
      - {t_s: 13.0, button: true}
      - {t_s: 13.1, button: false}
      - {t_s: 14.5, button: true}
      - {t_s: 14.6, button: false}

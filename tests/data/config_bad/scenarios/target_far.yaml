# a keyframe 1e308 m forward: beyond the workspace bound of docs/scenarios.md
name: target_far
hands:
  right:
    keyframes:
      - {t_s: 0.0}
      - {t_s: 1.0, xyz_m: [1e308, 0, 0]}

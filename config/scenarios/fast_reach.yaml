# Human-like motion (docs/scenarios.md "Human-like motion"): minimum-jerk reaches at a peak hand
# speed of 0.5 m/s and a wave, all in free space. The avatar's 3 s initialisation fade ends before
# the first move.
name: fast_reach
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0}
      - {t_s: 3.5}
      - {peak_speed_m_s: 0.5, xyz_m: [0.25, 0.0, 0.0]}
      - {t_s: 5.5}
      - {peak_speed_m_s: 0.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 7.0}
      - {peak_speed_m_s: 0.5, xyz_m: [0.05, 0.15, 0.0]}
      - {t_s: 8.5}
      - {peak_speed_m_s: 0.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 9.5}
      - wave: {amplitude_m: 0.05, frequency_hz: 1.25, axis: z, cycles: 2}
      - {t_s: 12.5}
  right:
    frame: start
    keyframes:
      - {t_s: 0.0}
      - {t_s: 3.5}
      - {peak_speed_m_s: 0.5, xyz_m: [0.25, 0.0, 0.0]}
      - {t_s: 5.5}
      - {peak_speed_m_s: 0.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 7.0}
      - {peak_speed_m_s: 0.5, xyz_m: [0.05, -0.15, 0.0]}
      - {t_s: 8.5}
      - {peak_speed_m_s: 0.5, xyz_m: [0.0, 0.0, 0.0]}
      - {t_s: 9.5}
      - wave: {amplitude_m: 0.05, frequency_hz: 1.25, axis: z, cycles: 2}
      - {t_s: 12.5}

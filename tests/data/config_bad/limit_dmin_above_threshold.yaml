# clamp distance beyond the threshold
operator:
  limit_avoidance: {t_p_deg: 5, d_min_p_deg: 6}

# observer thresholds swapped
operator:
  observer: {v_min: 500, v_max: 163}

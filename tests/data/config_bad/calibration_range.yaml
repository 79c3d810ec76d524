# fewer poses than the solve needs
calibration:
  ft:
    poses: 3

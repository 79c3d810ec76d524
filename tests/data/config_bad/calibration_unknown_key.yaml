# typo in the calibration block
calibration:
  ft:
    pose: 20

# gain curve points in the wrong order
link:
  ff_gain: {delay_ms: [300, 80]}

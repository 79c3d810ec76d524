# hands belong to avatar arms
hands:
  operator_left: {}

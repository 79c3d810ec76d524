# a budget over the thresholds
avatar:
  safety: {push_budget: 1.5}

# fractional integer
seed: 1.5

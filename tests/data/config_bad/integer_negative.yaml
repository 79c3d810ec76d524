# negative seed
seed: -3

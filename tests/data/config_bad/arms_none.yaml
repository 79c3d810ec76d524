# nothing to run
seed: 2
arms: {}

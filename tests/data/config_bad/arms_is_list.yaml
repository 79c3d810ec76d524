# arms as a list
arms: [1, 2]

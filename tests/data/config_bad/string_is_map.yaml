# map for a string
instance: {a: 1}

# a list used as a key
? [a, b]
: 1

# a scalar instead of a map
hello

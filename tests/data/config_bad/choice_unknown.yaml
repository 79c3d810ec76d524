# not one of the choices
clock: fast

# not one of the control modes
mode: autopilot

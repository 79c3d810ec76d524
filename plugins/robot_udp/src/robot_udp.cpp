// robot_udp backend (in progress)

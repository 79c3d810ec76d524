# Operator -> avatar hand command, one topic per side (rt/telemand/<side>/teleop_command in DDS,
# /telemand/<side>/teleop_command in ROS 2). Mirrors daemon/link/idl/telemand_msgs.idl field by field.
uint64 session            # random id of the sender's link run
uint64 seq                # per-topic sequence, starts at 1
uint64 send_time_ns       # sender CLOCK_MONOTONIC at write, ns
uint64 source_stamp_ns    # operator arm cycle time of the command, ns
uint64 source_seq         # shm ring sequence of the command
uint32 flags              # bit 0: valid pose; bit 1: hand command valid; bits 2-4: tracker mode (docs/modes.md)
float64[3] p_common_hand  # goal hand position, common frame, m
float64[4] quat_common_hand   # goal hand orientation (w, x, y, z)
float64[6] twist_common_hand  # operator hand twist (v m/s, w rad/s), common frame
float64[20] glove_q_rad   # glove joint angles, rad (4 per finger, thumb first)
float64[2] energy_in_j    # passivity: energy into the channel at the operator port since its start (translational, rotational), J
float64[2] energy_out_j   # passivity: energy out of the channel at the operator port since its start, J

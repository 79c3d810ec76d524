# Avatar -> operator feedback, one topic per side (rt/telemand/<side>/avatar_feedback in DDS).
# Mirrors daemon/link/idl/telemand_msgs.idl field by field.
uint64 session
uint64 seq
uint64 send_time_ns       # sender CLOCK_MONOTONIC at write, ns
uint64 source_stamp_ns    # avatar arm cycle time of the record, ns
uint64 source_seq
uint64 echo_seq           # seq of the newest command the avatar link received
uint64 echo_send_time_ns  # that command's send_time_ns (operator clock)
uint64 echo_hold_ns       # time from that command's arrival to this send, ns
uint32 state              # avatar ArmState: 0 idle 1 initialising 2 tracking 3 holding 4 stopped 5 fault
uint32 n_joints
float64[6] wrench_hand        # avatar wrist wrench (Fx Fy Fz N, Tx Ty Tz Nm), hand frame
float64[6] wrench_ext_hand    # arm-estimated external wrench, hand frame
float64[8] q_avatar_rad
float64[12] finger_current_ma
uint32 n_hand_channels
float64[2] energy_in_j    # passivity: energy into the channel at the avatar port since its start (translational, rotational), J
float64[2] energy_out_j   # passivity: energy out of the channel at the avatar port since its start, J

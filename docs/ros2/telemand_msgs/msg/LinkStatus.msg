# Link status, both directions, 10 Hz (rt/telemand/link_status in DDS). NTP-style clock-offset
# ping/pong plus the sender's receive-side link figures. Mirrors daemon/link/idl/telemand_msgs.idl.
uint64 session
uint64 seq
uint64 send_time_ns
uint32 role                  # 1 operator, 2 avatar
uint32 flags                 # bit 0: sender sees the peer alive
uint64 echo_session          # session of the peer status echoed (0: none yet)
uint64 echo_send_time_ns     # t1: that status's send_time_ns (peer clock)
uint64 echo_receive_time_ns  # t2: its arrival time (sender clock)
float64 rx_latency_ms        # sender's receive direction: mean one-way latency, ms
float64 rx_jitter_ms         # interarrival jitter (RFC 3550), ms
float64 rx_loss_ratio        # lost / expected over the last window
uint64 rx_received
uint64 rx_lost
uint64 rx_out_of_order
uint64 rx_stale

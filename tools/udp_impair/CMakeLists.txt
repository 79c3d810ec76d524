# udp_impair: userspace UDP impairment proxy for the link tests (delay, jitter, loss, reordering,
# duplication, link cuts); this kernel has no netem. docs/link.md "Testing".
add_executable(udp_impair udp_impair.cpp)
target_link_libraries(udp_impair PRIVATE telemand_shm Threads::Threads)

# udp_impair: userspace UDP impairment proxy for the link tests and the robot process behind a
# network (delay, jitter, loss, reordering, duplication, link cuts; one-way maps and two-way relays);
# this kernel has no netem. docs/link.md "Testing". The model (model.hpp) is header-only and
# tested on fake time (tests/tools/test_udp_impair_model.cpp).
add_library(udp_impair_model INTERFACE)
target_include_directories(udp_impair_model INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
add_executable(udp_impair udp_impair.cpp)
target_link_libraries(udp_impair PRIVATE udp_impair_model telemand_shm Threads::Threads)

# udp_impair: userspace UDP impairment proxy for the link tests and the robot process behind a
# network (delay, jitter, loss, loss bursts, delay outliers, reordering, duplication, link cuts;
# one-way maps and two-way relays); this kernel has no netem. docs/link.md "Testing". The
# impairment is the link model of telemand_rt (rt/include/telemand/rt/link_model.hpp, the one the
# daemon's `emulation` uses); the command line (options.hpp) is a library of its own so that
# tests/tools/test_udp_impair_options.cpp checks it against the daemon's configuration reader.
add_library(udp_impair_options STATIC src/options.cpp)
target_include_directories(udp_impair_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(udp_impair_options PUBLIC telemand_rt)
add_executable(udp_impair udp_impair.cpp)
target_link_libraries(udp_impair PRIVATE udp_impair_options telemand_shm Threads::Threads)

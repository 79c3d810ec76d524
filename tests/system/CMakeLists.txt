# Every tests/system/test_*.cpp is one GoogleTest executable: whole-daemon runs in lockstep time.
file(GLOB TELEMAND_TESTS_system CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_system})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(system_${stem} SOURCES ${src} LIBS telemand_daemon_lib LABELS system TIMEOUT 900)
  add_dependencies(system_${stem} telemand_sim_ode telemand_fault_inject)
endforeach()

# End to end over RDT (docs/rdt.md): two realtime runs of reach_press, avatar_left's wrist sensor
# built in vs rdt_ft <- UDP <- telemand-ft-emulator <- probe ring. Needs the backends:/slots:
# configuration (issue #14 item 1); until the daemon accepts it the script exits 77 (skipped).
add_test(NAME system_test_rdt_end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_rdt_end_to_end.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/rdt_end_to_end)
set_tests_properties(system_test_rdt_end_to_end PROPERTIES LABELS "system;e2e" TIMEOUT 300 SKIP_RETURN_CODE 77)

# End to end over the robot process (docs/robot_udp.md): telemand-robot serves the four arms over
# loopback UDP, the daemon runs them device-clocked through robot_udp; every arm tracking, the
# robot's counters consistent; SIGKILL of the robot faults every arm (the device-clock watchdog),
# a restarted robot and `telemandctl recover all` bring them back to tracking.
add_test(NAME system_test_robot_end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_robot_end_to_end.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/robot_end_to_end)
set_tests_properties(system_test_robot_end_to_end PROPERTIES LABELS "system;e2e" TIMEOUT 400)

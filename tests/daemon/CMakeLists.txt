# Every tests/daemon/test_*.cpp is one GoogleTest executable (public headers only).
file(GLOB TELEMAND_TESTS_daemon CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_daemon})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(daemon_${stem} SOURCES ${src} LIBS telemand_daemon_lib LABELS daemon)
  add_dependencies(daemon_${stem} telemand_sim_ode telemand_fault_inject telemand)
  target_compile_definitions(daemon_${stem} PRIVATE TELEMAND_EXE="$<TARGET_FILE:telemand>")
  # The service tests run the daemon on the fake backend with fault injection (tests/plugins/fake).
  if(TARGET telemand_fake_daemon)
    add_dependencies(daemon_${stem} telemand_fake_daemon)
    target_compile_definitions(daemon_${stem} PRIVATE TELEMAND_FAKE_DAEMON_PLUGIN="$<TARGET_FILE:telemand_fake_daemon>")
  endif()
endforeach()

# test_arm_roles: the roles on an in-test arm device (tests/daemon/fake), a shared library the test
# links and the plugin loader opens by path (one device state for both).
add_library(telemand_test_arm_device SHARED fake/arm_device.cpp)
target_include_directories(telemand_test_arm_device PUBLIC ${CMAKE_SOURCE_DIR}/plugins/include)
target_link_libraries(daemon_test_arm_roles PRIVATE telemand_test_arm_device)
target_include_directories(daemon_test_arm_roles PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(daemon_test_arm_roles PRIVATE
  TELEMAND_TEST_ARM_DEVICE="$<TARGET_FILE:telemand_test_arm_device>")

# test_backend_instances: two backend instances in one daemon, the second the in-test device above.
target_link_libraries(daemon_test_backend_instances PRIVATE telemand_test_arm_device)
target_include_directories(daemon_test_backend_instances PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(daemon_test_backend_instances PRIVATE
  TELEMAND_TEST_ARM_DEVICE="$<TARGET_FILE:telemand_test_arm_device>")

# test_cycle_stages: the stage stamps and deadline misses on the in-test arm device (its read_arm stalls).
target_link_libraries(daemon_test_cycle_stages PRIVATE telemand_test_arm_device)
target_include_directories(daemon_test_cycle_stages PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(daemon_test_cycle_stages PRIVATE
  TELEMAND_TEST_ARM_DEVICE="$<TARGET_FILE:telemand_test_arm_device>")

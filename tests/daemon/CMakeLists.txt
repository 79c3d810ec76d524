# Every tests/daemon/test_*.cpp is one GoogleTest executable (they may include daemon/src headers).
file(GLOB TELEMAND_TESTS_daemon CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_daemon})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(daemon_${stem} SOURCES ${src} LIBS telemand_daemon_lib LABELS daemon)
  target_include_directories(daemon_${stem} PRIVATE ${CMAKE_SOURCE_DIR}/daemon/src)
  add_dependencies(daemon_${stem} telemand_sim_ode telemand_fault_inject telemand)
  target_compile_definitions(daemon_${stem} PRIVATE TELEMAND_EXE="$<TARGET_FILE:telemand>")
  # The service tests run the daemon on the fake backend with fault injection (tests/plugins/fake).
  if(TARGET telemand_fake_daemon)
    add_dependencies(daemon_${stem} telemand_fake_daemon)
    target_compile_definitions(daemon_${stem} PRIVATE TELEMAND_FAKE_DAEMON_PLUGIN="$<TARGET_FILE:telemand_fake_daemon>")
  endif()
endforeach()

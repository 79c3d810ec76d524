# Every tests/system/test_*.cpp is one GoogleTest executable: whole-daemon runs in lockstep time.
file(GLOB TELEMAND_TESTS_system CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_system})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(system_${stem} SOURCES ${src} LIBS telemand_daemon_lib LABELS system TIMEOUT 900)
  add_dependencies(system_${stem} telemand_sim_ode telemand_fault_inject)
endforeach()

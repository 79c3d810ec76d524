# Every tests/rt/test_*.cpp is one GoogleTest executable.
file(GLOB TELEMAND_TESTS_rt CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_rt})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(rt_${stem} SOURCES ${src} LIBS telemand_rt PkgConfig::URDFDOM LABELS rt)
endforeach()
# Model tests read YAML (reference FK file, config/telemand.yaml arms section).
foreach(t rt_test_urdf_to_kdl rt_test_arm_model)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE PkgConfig::YAMLCPP)
  endif()
endforeach()

# Scenario files are read by config/reader (telemand_scenario_file).
foreach(t rt_test_scenario rt_test_scenario_tracker)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE telemand_scenario_file)
  endif()
endforeach()

# ThreadSanitizer build of the parameter mailbox stress (header-only template; plain main(), as
# shm_test_ring_tsan: the system gtest is not TSan-instrumented).
add_executable(rt_test_param_mailbox_tsan param_mailbox_tsan.cpp)
target_include_directories(rt_test_param_mailbox_tsan PRIVATE ${CMAKE_SOURCE_DIR}/rt/include ${CMAKE_SOURCE_DIR}/tests)
target_compile_options(rt_test_param_mailbox_tsan PRIVATE -O1 -g -fsanitize=thread)
target_link_options(rt_test_param_mailbox_tsan PRIVATE -fsanitize=thread)
target_link_libraries(rt_test_param_mailbox_tsan PRIVATE Threads::Threads)
add_test(NAME rt_test_param_mailbox_tsan COMMAND rt_test_param_mailbox_tsan)
set_tests_properties(rt_test_param_mailbox_tsan PROPERTIES
  ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1" LABELS "rt;tsan" TIMEOUT 300)

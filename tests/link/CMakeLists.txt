# Every tests/link/test_*.cpp is one GoogleTest executable: the split-deployment link (docs/link.md).
# test_netns_* run two telemand daemons in network namespaces (root needed; they skip otherwise).
file(GLOB TELEMAND_TESTS_link CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_link})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(link_${stem} SOURCES ${src} LIBS telemand_link LABELS link TIMEOUT 600)
  target_compile_definitions(link_${stem} PRIVATE
    TELEMAND_DAEMON_EXE="$<TARGET_FILE:telemand>"
    TELEMAND_UDP_IMPAIR_EXE="$<TARGET_FILE:udp_impair>")
  add_dependencies(link_${stem} udp_impair)
  if(stem MATCHES "^test_netns")
    add_dependencies(link_${stem} telemand telemand_sim_ode)
    set_tests_properties(link_${stem} PROPERTIES RUN_SERIAL TRUE)
  endif()
endforeach()

# The daemon's side without DDS: config keys, the operator arms applying the link gain (arm tasks
# on sim_ode, allocation guard), telemandctl showing the link ring.
if(TARGET link_test_link_daemon)
  target_link_libraries(link_test_link_daemon PRIVATE telemand_daemon_lib)
  target_compile_definitions(link_test_link_daemon PRIVATE TELEMANDCTL_EXE="$<TARGET_FILE:telemandctl>")
  add_dependencies(link_test_link_daemon telemandctl telemand_sim_ode)
endif()

# A participant that tries to publish commands (security tests).
find_package(CycloneDDS REQUIRED)
# Raw DDS writers of the telemand types (content checks).
if(TARGET link_test_link_invalid)
  target_link_libraries(link_test_link_invalid PRIVATE telemand_link_idl CycloneDDS::ddsc)
endif()
add_executable(link_rogue link_rogue.cpp)
target_link_libraries(link_rogue PRIVATE telemand_link_idl CycloneDDS::ddsc)
foreach(t link_test_link_security link_test_netns_split)
  if(TARGET ${t})
    add_dependencies(${t} link_rogue)
    target_compile_definitions(${t} PRIVATE TELEMAND_LINK_ROGUE_EXE="$<TARGET_FILE:link_rogue>")
  endif()
endforeach()

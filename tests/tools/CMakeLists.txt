# Every tests/tools/test_*.cpp is one GoogleTest executable. They run the built telemandctl,
# whose path they get as TELEMANDCTL_PATH; test_install also installs the built tree (cmake
# --install --component telemand) and runs the installed telemand.
file(GLOB TELEMAND_TESTS_tools CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_tools})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(tools_${stem} SOURCES ${src} LIBS telemand_shm LABELS tools TIMEOUT 120)
  target_compile_definitions(tools_${stem} PRIVATE TELEMANDCTL_PATH="$<TARGET_FILE:telemandctl>"
    TELEMAND_EXE="$<TARGET_FILE:telemand>" TELEMAND_CMAKE_COMMAND="${CMAKE_COMMAND}")
  add_dependencies(tools_${stem} telemandctl telemand telemand_sim_ode)
endforeach()
# cmake --install renders the unit and the .pc into the build tree (build/install, build/sdk)
# before copying them: one installing test at a time (also sdk_install_build_run, deb_package).
set_tests_properties(tools_test_install PROPERTIES RESOURCE_LOCK telemand_build_install)
# The device table test runs the shipped configuration with fault_inject wrapping sim_ode.
add_dependencies(tools_test_telemandctl_devices telemand_fault_inject)
# Three lockstep runs, one paced at real time, and node reading every message back.
set_tests_properties(tools_test_telemandctl_mcap PROPERTIES TIMEOUT 300)

# telemandctl serve (the Foxglove WebSocket live view): a lockstep daemon paced at real time,
# serve, and node scripts with the protocol's reference client (@foxglove/ws-protocol over ws from
# tests/npm/node_modules, which `make npm-deps` installs; the test fails naming it when missing).
# basic: serverInfo, channels and schemas, CDR decoding, subscribe/unsubscribe, --bind;
# hostile: malformed input, oversized and fragmented frames, 10,000 subscribes, many clients, a
# client that never reads.
foreach(mode basic hostile)
  add_test(NAME tools_serve_${mode}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/serve_test.sh $<TARGET_FILE:telemand> $<TARGET_FILE:telemandctl>
      ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/tests/npm/node_modules ${mode})
  set_tests_properties(tools_serve_${mode} PROPERTIES LABELS tools TIMEOUT 300)
endforeach()

# udp_impair: the binary's two-way relay on loopback; its command line against the daemon's
# `emulation` reader (the link model itself: tests/rt/test_link_model).
target_compile_definitions(tools_test_udp_impair PRIVATE TELEMAND_UDP_IMPAIR_EXE="$<TARGET_FILE:udp_impair>")
add_dependencies(tools_test_udp_impair udp_impair)
target_link_libraries(tools_test_udp_impair_options PRIVATE udp_impair_options telemand_daemon_lib)
target_compile_definitions(tools_test_udp_impair_options PRIVATE TELEMAND_UDP_IMPAIR_EXE="$<TARGET_FILE:udp_impair>")
add_dependencies(tools_test_udp_impair_options udp_impair)

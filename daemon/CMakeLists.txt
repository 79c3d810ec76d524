# telemand_daemon_lib: process life cycle (config, runtime, arm cycles); telemand: the executable.
add_library(telemand_daemon_lib STATIC
  src/config.cpp src/config_control.cpp src/arm_cycle.cpp src/cycle_stages.cpp src/device_checks.cpp src/device_supervisor.cpp src/device_table.cpp src/runtime.cpp src/link_config.cpp src/reload.cpp src/backend_set.cpp)
# The arm cycle's roles and their setup from the configuration (daemon/include/telemand/daemon/arm_cycle.hpp).
target_sources(telemand_daemon_lib PRIVATE src/operator_arm.cpp src/avatar_arm.cpp src/arm_setup.cpp
  src/tracking_error.cpp)
# F/T calibration sequencer, config writer, hands config (docs/calibration.md, docs/hands.md).
target_sources(telemand_daemon_lib PRIVATE src/config_writer.cpp src/config_hands.cpp src/calibration.cpp src/config_mode.cpp)
target_include_directories(telemand_daemon_lib PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(telemand_daemon_lib PUBLIC telemand_config_reader telemand_scenario_file telemand_rt telemand_shm
  telemand_plugins PkgConfig::YAMLCPP PkgConfig::KDL)
# The flight recorder (docs/recording.md "Flight recorder"): the channels and the MCAP writer of
# telemandctl (telemand_recording, tools/telemandctl/CMakeLists.txt), on threads of its own.
target_sources(telemand_daemon_lib PRIVATE src/flight_recorder.cpp)
target_link_libraries(telemand_daemon_lib PRIVATE telemand_recording)
set_source_files_properties(src/flight_recorder.cpp PROPERTIES COMPILE_DEFINITIONS TELEMAND_VERSION_STRING="${PROJECT_VERSION}")
# systemd service protocol (sd_notify) and journal-aware log lines (docs/service.md).
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
target_sources(telemand_daemon_lib PRIVATE src/log.cpp src/service.cpp)
target_link_libraries(telemand_daemon_lib PUBLIC PkgConfig::SYSTEMD)

add_executable(telemand src/main.cpp)
target_link_libraries(telemand PRIVATE telemand_daemon_lib)
# The daemon finds plugins next to itself after install (../lib/telemand/plugins) and in the build tree.
add_dependencies(telemand telemand_sim_ode)
install(TARGETS telemand RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT telemand)

# telemand_link: the split-deployment link over Cyclone DDS (daemon/link/, docs/link.md).
add_subdirectory(link)
# Roles operator/avatar: the runtime starts the link (link_runtime.cpp: ring spec, construction).
target_sources(telemand_daemon_lib PRIVATE src/link_runtime.cpp)
target_link_libraries(telemand_daemon_lib PUBLIC telemand_link)

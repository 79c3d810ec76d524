# telemand_daemon_lib: process life cycle (config, runtime, arm tasks); telemand: the executable.
add_library(telemand_daemon_lib STATIC
  src/yaml_reader.cpp src/config.cpp src/events.cpp src/arm_task.cpp src/runtime.cpp)
target_include_directories(telemand_daemon_lib PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(telemand_daemon_lib PUBLIC telemand_rt telemand_shm telemand_plugins PkgConfig::YAMLCPP PkgConfig::KDL)

add_executable(telemand src/main.cpp)
target_link_libraries(telemand PRIVATE telemand_daemon_lib)
# The daemon finds plugins next to itself after install (../lib/telemand/plugins) and in the build tree.
add_dependencies(telemand telemand_sim_ode)
install(TARGETS telemand RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

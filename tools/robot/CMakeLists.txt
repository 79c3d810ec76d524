# telemand-robot: the simulation as a robot process over UDP (docs/robot_udp.md). It creates the
# simulation instance of the daemon's configuration with the daemon's own code
# (daemon/src/backend_set.cpp) and speaks the wire format of plugins/robot_udp.
add_executable(telemand-robot robot.cpp)
target_include_directories(telemand-robot PRIVATE ${CMAKE_SOURCE_DIR}/daemon/src)
target_link_libraries(telemand-robot PRIVATE telemand_daemon_lib telemand_robot_udp_wire Threads::Threads)
add_dependencies(telemand-robot telemand_sim_ode telemand_robot_udp)
install(TARGETS telemand-robot RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT telemand)

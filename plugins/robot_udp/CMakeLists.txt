# robot_udp: the daemon's backend for telemand-robot (tools/robot), a device-clocked arm over UDP
# (docs/robot_udp.md). telemand_robot_udp_wire: the wire format's codec and the robot side's
# exchange rules, shared by the plugin, the robot process and the tests.
add_library(telemand_robot_udp_wire STATIC src/wire.cpp src/exchange.cpp)
target_include_directories(telemand_robot_udp_wire PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(telemand_robot_udp_wire PUBLIC telemand_plugins telemand_shm)

add_library(telemand_robot_udp MODULE src/robot_udp.cpp)
set_target_properties(telemand_robot_udp PROPERTIES
  PREFIX "lib"
  OUTPUT_NAME telemand_robot_udp
  LIBRARY_OUTPUT_DIRECTORY ${TELEMAND_BUILD_PLUGIN_DIR}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_link_options(telemand_robot_udp PRIVATE "LINKER:--exclude-libs,ALL" "LINKER:--no-undefined")
target_link_libraries(telemand_robot_udp PRIVATE telemand_robot_udp_wire telemand_config_reader telemand_shm
  PkgConfig::YAMLCPP Threads::Threads)
install(TARGETS telemand_robot_udp LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/telemand/plugins COMPONENT telemand)

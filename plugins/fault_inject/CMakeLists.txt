# fault_inject: wraps a simulation backend and corrupts chosen device slots in chosen time windows
# (docs/safety.md "Fault injection"). A MODULE library libtelemand_fault_inject.so beside sim_ode.
add_library(telemand_fault_inject MODULE src/fault_inject.cpp)
set_target_properties(telemand_fault_inject PROPERTIES
  PREFIX "lib"
  OUTPUT_NAME telemand_fault_inject
  LIBRARY_OUTPUT_DIRECTORY ${TELEMAND_BUILD_PLUGIN_DIR}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_link_options(telemand_fault_inject PRIVATE "LINKER:--exclude-libs,ALL" "LINKER:--no-undefined")
target_link_libraries(telemand_fault_inject PRIVATE telemand_config_reader telemand_plugins telemand_shm PkgConfig::YAMLCPP)
add_dependencies(telemand_fault_inject telemand_sim_ode)
install(TARGETS telemand_fault_inject LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/telemand/plugins COMPONENT telemand)

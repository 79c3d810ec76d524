# sim_ode: the default backend, an ODE simulation of both sides (docs/sim_ode.md).
# A MODULE library libtelemand_sim_ode.so in ${TELEMAND_BUILD_PLUGIN_DIR}, loaded with dlopen.
file(GLOB TELEMAND_SIM_ODE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(telemand_sim_ode MODULE ${TELEMAND_SIM_ODE_SOURCES})
set_target_properties(telemand_sim_ode PROPERTIES
  PREFIX "lib"
  OUTPUT_NAME telemand_sim_ode
  LIBRARY_OUTPUT_DIRECTORY ${TELEMAND_BUILD_PLUGIN_DIR}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
# include/telemand/sim_ode: the options, the F/T sensor model and the seeded generator, which the
# unit tests (tests/plugins/test_sim_ode_units.cpp) exercise directly; src/: the rest.
target_include_directories(telemand_sim_ode PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/src
  ${CMAKE_SOURCE_DIR}/plugins/include)
# Only telemand_backend_entry is exported; the statically linked telemand_rt and the reader
# (config/reader) stay private so they cannot clash with the host's own copies.
target_link_options(telemand_sim_ode PRIVATE "LINKER:--exclude-libs,ALL" "LINKER:--no-undefined")
target_link_libraries(telemand_sim_ode PRIVATE telemand_scenario_file telemand_config_reader telemand_rt PkgConfig::ODE PkgConfig::URDFDOM PkgConfig::YAMLCPP
  Eigen3::Eigen)
install(TARGETS telemand_sim_ode LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/telemand/plugins COMPONENT telemand)

# telemand_plugins: the backend ABI header and the host-side loader (dlopen, version check).
file(GLOB TELEMAND_PLUGINS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(telemand_plugins STATIC ${TELEMAND_PLUGINS_SOURCES})
target_include_directories(telemand_plugins PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(telemand_plugins PUBLIC ${CMAKE_DL_LIBS})
# default_search_dirs(): <exe>/../<libdir>/telemand/plugins, the build tree's plugin directory,
# then the configured install directory.
target_compile_definitions(telemand_plugins PRIVATE
  TELEMAND_BUILD_PLUGIN_DIR="${TELEMAND_BUILD_PLUGIN_DIR}"
  TELEMAND_PLUGIN_INSTALL_DIR="${TELEMAND_PLUGIN_INSTALL_DIR}"
  TELEMAND_PLUGIN_INSTALL_RELDIR="${CMAKE_INSTALL_LIBDIR}/telemand/plugins")

# Backends are MODULE libraries named libtelemand_<name>.so, all placed in one directory.
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${TELEMAND_BUILD_PLUGIN_DIR})
add_subdirectory(sim_ode)
add_subdirectory(fault_inject)
add_subdirectory(rdt_ft)
add_subdirectory(robot_udp)

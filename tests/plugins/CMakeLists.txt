# Every tests/plugins/test_*.cpp is one GoogleTest executable. The sim_ode tests load the plugin
# from ${TELEMAND_BUILD_PLUGIN_DIR}, so they depend on it being built.
find_package(PkgConfig REQUIRED)

# Fake backends for the loader tests: libtelemand_fake_<variant>.so in fake_plugins/.
set(TELEMAND_FAKE_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/fake_plugins)
set(fake_variants ok abi table create none daemon)
set(fake_index 1)
foreach(variant ${fake_variants})
  add_library(telemand_fake_${variant} MODULE fake/fake_backend.c)
  target_include_directories(telemand_fake_${variant} PRIVATE ${CMAKE_SOURCE_DIR}/plugins/include)
  target_compile_definitions(telemand_fake_${variant} PRIVATE FAKE_VARIANT=${fake_index})
  set_target_properties(telemand_fake_${variant} PROPERTIES PREFIX "lib" OUTPUT_NAME telemand_fake_${variant}
    LIBRARY_OUTPUT_DIRECTORY ${TELEMAND_FAKE_PLUGIN_DIR} C_VISIBILITY_PRESET hidden)
  list(APPEND fake_targets telemand_fake_${variant})
  math(EXPR fake_index "${fake_index} + 1")
endforeach()

# Sources of the plugin whose internals some tests exercise directly (filter, options).
set(SIM_ODE_SRC ${CMAKE_SOURCE_DIR}/plugins/sim_ode/src)

file(GLOB TELEMAND_TESTS_plugins CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_plugins})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(plugins_${stem} SOURCES ${src} ${CMAKE_SOURCE_DIR}/tests/common/alloc_guard.cpp
    LIBS telemand_plugins telemand_rt PkgConfig::URDFDOM LABELS plugins TIMEOUT 600)
  target_compile_definitions(plugins_${stem} PRIVATE TELEMAND_FAKE_PLUGIN_DIR="${TELEMAND_FAKE_PLUGIN_DIR}")
  add_dependencies(plugins_${stem} telemand_sim_ode ${fake_targets})
endforeach()

# The sensor model and option parser, compiled into their unit test.
if(TARGET plugins_test_sim_ode_units)
  target_sources(plugins_test_sim_ode_units PRIVATE ${SIM_ODE_SRC}/ft_sensor_model.cpp ${SIM_ODE_SRC}/options.cpp)
  target_include_directories(plugins_test_sim_ode_units PRIVATE ${CMAKE_SOURCE_DIR}/plugins/sim_ode/include
    ${CMAKE_SOURCE_DIR}/plugins/include)
  target_link_libraries(plugins_test_sim_ode_units PRIVATE telemand_config_reader PkgConfig::YAMLCPP)
endif()

# test_sim_ode_load also loads fault_inject (wrapping sim_ode).
add_dependencies(plugins_test_sim_ode_load telemand_fault_inject)
# The RDT F/T backend against hand-written datagrams and the sensor emulator (docs/rdt.md).
if(TARGET plugins_test_rdt_ft)
  target_link_libraries(plugins_test_rdt_ft PRIVATE telemand_rdt_ft_protocol ${CMAKE_DL_LIBS})
  add_dependencies(plugins_test_rdt_ft telemand_rdt_ft telemand-ft-emulator)
  target_compile_definitions(plugins_test_rdt_ft PRIVATE
    TELEMAND_RDT_FT_PLUGIN="$<TARGET_FILE:telemand_rdt_ft>"
    TELEMAND_FT_EMULATOR="$<TARGET_FILE:telemand-ft-emulator>")
endif()
# The robot UDP wire format and exchange rules against docs/robot_udp.md's tables and hand counts.
foreach(t plugins_test_robot_udp_wire plugins_test_robot_exchange)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE telemand_robot_udp_wire)
  endif()
endforeach()
if(TARGET plugins_test_robot_udp_backend)
  target_link_libraries(plugins_test_robot_udp_backend PRIVATE telemand_robot_udp_wire telemand_shm ${CMAKE_DL_LIBS})
  add_dependencies(plugins_test_robot_udp_backend telemand_robot_udp)
endif()
if(TARGET plugins_test_robot_process)
  target_link_libraries(plugins_test_robot_process PRIVATE telemand_shm ${CMAKE_DL_LIBS})
  add_dependencies(plugins_test_robot_process telemand_robot_udp telemand-robot)
endif()

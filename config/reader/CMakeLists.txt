# telemand_config_reader: the one strict YAML reader (yaml_reader.hpp) of the daemon
# configuration, the scenarios and the backends' options. Depends on yaml-cpp only.
add_library(telemand_config_reader STATIC src/yaml_reader.cpp)
target_include_directories(telemand_config_reader PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(telemand_config_reader PUBLIC PkgConfig::YAMLCPP)

# telemand_scenario_file: scenario files (scenario_file.hpp) read into rt::Scenario through the
# reader; the daemon reads the scenario and hands it to the backend (backend_abi.h tm_scenario).
add_library(telemand_scenario_file STATIC src/scenario_file.cpp)
target_include_directories(telemand_scenario_file PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(telemand_scenario_file PUBLIC telemand_config_reader telemand_rt)

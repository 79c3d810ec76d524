# Every tests/rt/test_*.cpp is one GoogleTest executable.
file(GLOB TELEMAND_TESTS_rt CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_rt})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(rt_${stem} SOURCES ${src} LIBS telemand_rt PkgConfig::URDFDOM LABELS rt)
endforeach()
# Model tests read YAML (reference FK file, config/telemand.yaml arms section).
foreach(t rt_test_urdf_to_kdl rt_test_arm_model)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE PkgConfig::YAMLCPP)
  endif()
endforeach()

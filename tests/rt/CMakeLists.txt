# Every tests/rt/test_*.cpp is one GoogleTest executable.
file(GLOB TELEMAND_TESTS_rt CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_rt})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(rt_${stem} SOURCES ${src} LIBS telemand_rt PkgConfig::URDFDOM LABELS rt)
endforeach()

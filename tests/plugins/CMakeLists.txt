# Every tests/plugins/test_*.cpp is one GoogleTest executable.
file(GLOB TELEMAND_TESTS_plugins CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_plugins})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(plugins_${stem} SOURCES ${src} LIBS telemand_plugins telemand_rt LABELS plugins)
endforeach()

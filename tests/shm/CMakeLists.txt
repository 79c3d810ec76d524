# Every tests/shm/test_*.cpp is one GoogleTest executable.
file(GLOB TELEMAND_TESTS_shm CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_shm})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(shm_${stem} SOURCES ${src} LIBS telemand_shm LABELS shm)
endforeach()

# Every tests/tools/test_*.cpp is one GoogleTest executable. They run the built telemandctl,
# whose path they get as TELEMANDCTL_PATH.
file(GLOB TELEMAND_TESTS_tools CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_tools})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(tools_${stem} SOURCES ${src} LIBS telemand_shm LABELS tools TIMEOUT 120)
  target_compile_definitions(tools_${stem} PRIVATE TELEMANDCTL_PATH="$<TARGET_FILE:telemandctl>")
  add_dependencies(tools_${stem} telemandctl)
endforeach()

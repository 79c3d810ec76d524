# Every tests/eval/test_*.cpp is one GoogleTest executable: the metrics on hand-worked signals.
file(GLOB TELEMAND_TESTS_eval CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_eval})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(eval_${stem} SOURCES ${src} LIBS telemand_eval LABELS eval)
endforeach()

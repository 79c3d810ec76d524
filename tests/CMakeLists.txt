find_package(GTest REQUIRED)
find_package(benchmark QUIET)

# telemand_add_gtest(<name> SOURCES ... LIBS ... [LABELS ...] [TIMEOUT s])
function(telemand_add_gtest name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    TELEMAND_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    TELEMAND_BINARY_DIR="${CMAKE_BINARY_DIR}"
    TELEMAND_PLUGIN_DIR="${TELEMAND_BUILD_PLUGIN_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}")
endfunction()

add_subdirectory(rt)
add_subdirectory(shm)
add_subdirectory(plugins)
add_subdirectory(daemon)
add_subdirectory(tools)
add_subdirectory(system)
add_subdirectory(eval)
add_subdirectory(bench)
add_subdirectory(rtsan)
add_subdirectory(link)
add_subdirectory(fuzz)
add_subdirectory(sdk)
add_subdirectory(deb)

# The code checks' configuration (docs/style.md): tools/lint/lint.sh format and .clang-tidy flag
# and allow what the document says. The checks themselves run from `make test` before ctest.
add_test(NAME lint_config COMMAND ${CMAKE_SOURCE_DIR}/tests/lint/test_lint_config.sh
  ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/lint_config_test)
set_tests_properties(lint_config PROPERTIES LABELS "lint" TIMEOUT 120)

# Every tests/bench/bench_*.cpp is one benchmark executable; `make bench` (target `benchmarks`)
# builds and runs them all. Files that use Google Benchmark (#include <benchmark/benchmark.h>)
# are skipped when it is not installed; the others bring their own main(). Every benchmark
# links telemand_shm and telemand_rt; those including telemand/daemon/ headers also the daemon.
add_custom_target(benchmarks)
file(GLOB TELEMAND_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${TELEMAND_BENCH_SOURCES})
  get_filename_component(stem ${src} NAME_WE)
  file(READ ${src} bench_text)
  string(FIND "${bench_text}" "benchmark/benchmark.h" uses_gbench)
  if(NOT uses_gbench EQUAL -1 AND NOT TARGET benchmark::benchmark)
    message(STATUS "Google Benchmark not found: skipping ${stem}")
    continue()
  endif()
  add_executable(${stem} ${src})
  target_link_libraries(${stem} PRIVATE telemand_shm telemand_rt)
  if(TARGET benchmark::benchmark)
    target_link_libraries(${stem} PRIVATE benchmark::benchmark)
  endif()
  string(FIND "${bench_text}" "telemand/daemon/" uses_daemon)
  if(NOT uses_daemon EQUAL -1 AND NOT stem STREQUAL "bench_link")  # whole-cycle benchmarks run the daemon runtime and its plugins
    target_link_libraries(${stem} PRIVATE telemand_daemon_lib)
    if(TARGET telemand_sim_ode)
      add_dependencies(${stem} telemand_sim_ode)
    endif()
  endif()
  if(stem STREQUAL "bench_link")  # the Cyclone DDS link (docs/link.md)
    target_link_libraries(${stem} PRIVATE telemand_link)
  endif()
  target_include_directories(${stem} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(${stem} PRIVATE
    TELEMAND_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    TELEMAND_BINARY_DIR="${CMAKE_BINARY_DIR}"
    TELEMAND_PLUGIN_DIR="${TELEMAND_BUILD_PLUGIN_DIR}")
  add_dependencies(benchmarks ${stem})
endforeach()

# tests/bench/rt_floor.py (wake-up latency against cyclictest, run by `make bench`): its parser,
# quantiles and ratio table against canned inputs worked out by hand (test_rt_floor.py), and a
# rewritten variant of the shipped config checked by the daemon. No cyclictest, no timing.
add_test(NAME bench_rt_floor_parse COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_rt_floor.py)
set_tests_properties(bench_rt_floor_parse PROPERTIES LABELS bench TIMEOUT 120
  ENVIRONMENT "TELEMAND_SOURCE_DIR=${CMAKE_SOURCE_DIR};TELEMAND_EXE=$<TARGET_FILE:telemand>")

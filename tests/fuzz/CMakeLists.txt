# libFuzzer target for the configuration loader (load_config_text + the per-model checks), built
# by clang++-22 with -fsanitize=fuzzer,address,undefined. The main build uses g++, so the target
# is a separate CMake project (tests/fuzz/project) configured and built here as an
# ExternalProject, as tests/rtsan does. ctest runs it for a bounded time:
#   fuzz_config   20 s from a seed corpus (config/telemand.yaml, tests/data/config_bad/*.yaml);
#                 fails on any crash, sanitizer report, leak, timeout or exception other than
#                 ConfigError, and on a ConfigError message without "file:line:col: key: ".
# By hand (longer runs):  build/tests/fuzz/project/fuzz_config -max_total_time=600 \
#   build/tests/fuzz/corpus build/tests/fuzz/seeds
find_program(CLANGXX22 clang++-22)
if(NOT CLANGXX22)
  message(STATUS "clang++-22 not found: config fuzzer (tests/fuzz) skipped")
  return()
endif()
execute_process(COMMAND ${CLANGXX22} -print-file-name=libclang_rt.fuzzer-x86_64.a
  OUTPUT_VARIABLE TELEMAND_FUZZER_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT EXISTS "${TELEMAND_FUZZER_RUNTIME}")
  message(STATUS "libFuzzer runtime not found (Debian: libclang-rt-22-dev): tests/fuzz skipped")
  return()
endif()

get_filename_component(TELEMAND_FUZZ_SOURCE_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
set(TELEMAND_FUZZ_BINARY_DIR ${CMAKE_CURRENT_BINARY_DIR}/project)
set(TELEMAND_FUZZ_EXE ${TELEMAND_FUZZ_BINARY_DIR}/fuzz_config)

# Inputs are loaded as if they were <work>/a/b/c/fuzz.yaml: relative paths of the shipped file
# (urdf/, scenarios/) and of the bad corpus (../../../config/urdf/) both resolve there.
set(TELEMAND_FUZZ_WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
file(MAKE_DIRECTORY ${TELEMAND_FUZZ_WORK}/a/b/c ${CMAKE_CURRENT_BINARY_DIR}/corpus ${CMAKE_CURRENT_BINARY_DIR}/seeds)
file(CREATE_LINK ${TELEMAND_FUZZ_SOURCE_ROOT}/config ${TELEMAND_FUZZ_WORK}/config SYMBOLIC)
file(CREATE_LINK ${TELEMAND_FUZZ_SOURCE_ROOT}/config/urdf ${TELEMAND_FUZZ_WORK}/a/b/c/urdf SYMBOLIC)
file(CREATE_LINK ${TELEMAND_FUZZ_SOURCE_ROOT}/config/scenarios ${TELEMAND_FUZZ_WORK}/a/b/c/scenarios SYMBOLIC)
file(GLOB TELEMAND_FUZZ_SEEDS ${TELEMAND_FUZZ_SOURCE_ROOT}/config/telemand.yaml
  ${TELEMAND_FUZZ_SOURCE_ROOT}/tests/data/config_bad/*.yaml)
file(COPY ${TELEMAND_FUZZ_SEEDS} DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/seeds)

include(ExternalProject)
ExternalProject_Add(fuzz_config_build
  SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/project
  BINARY_DIR ${TELEMAND_FUZZ_BINARY_DIR}
  CMAKE_ARGS
    -DCMAKE_CXX_COMPILER=${CLANGXX22}
    -DCMAKE_BUILD_TYPE=RelWithDebInfo
    -DTELEMAND_SOURCE_DIR=${TELEMAND_FUZZ_SOURCE_ROOT}
    -DTELEMAND_FUZZ_FILE=${TELEMAND_FUZZ_WORK}/a/b/c/fuzz.yaml
  BUILD_ALWAYS ON          # the inner build tracks daemon/, rt/ and shm/ sources itself
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS ${TELEMAND_FUZZ_EXE})

add_test(NAME fuzz_config COMMAND ${TELEMAND_FUZZ_EXE}
  -max_total_time=20 -max_len=16384 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
  -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/
  -dict=${CMAKE_CURRENT_SOURCE_DIR}/config.dict
  ${CMAKE_CURRENT_BINARY_DIR}/corpus ${CMAKE_CURRENT_BINARY_DIR}/seeds)
set_tests_properties(fuzz_config PROPERTIES
  LABELS "fuzz" TIMEOUT 180
  ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")

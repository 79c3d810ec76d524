# Stand-alone project: the configuration loader of daemon/ (with the rt/ and shm/ code it uses)
# compiled by clang++-22 with libFuzzer, AddressSanitizer and UndefinedBehaviorSanitizer, linked
# into tests/fuzz/fuzz_config.cpp. Configured and built by tests/fuzz/CMakeLists.txt from the main
# build (ExternalProject); by hand:
#   cmake -S tests/fuzz/project -B build/fuzz -DCMAKE_CXX_COMPILER=clang++-22 \
#         -DTELEMAND_SOURCE_DIR=$PWD -DTELEMAND_FUZZ_FILE=/tmp/fuzz.yaml && cmake --build build/fuzz
cmake_minimum_required(VERSION 3.25)
project(telemand_fuzz LANGUAGES CXX)

set(TELEMAND_SOURCE_DIR "" CACHE PATH "Root of the telemand source tree")
set(TELEMAND_FUZZ_FILE "/tmp/telemand_fuzz/fuzz.yaml" CACHE FILEPATH "Name under which inputs are loaded")
if(NOT EXISTS "${TELEMAND_SOURCE_DIR}/daemon/src/config.cpp")
  message(FATAL_ERROR "TELEMAND_SOURCE_DIR='${TELEMAND_SOURCE_DIR}' is not the telemand source tree")
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "libFuzzer needs clang; got ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
# Same rule as the main build: never -march=native (Debian KDL's Eigen alignment).
# Libraries get coverage instrumentation without libFuzzer's main(); the target links it.
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
  -fno-omit-frame-pointer -Wall -Wextra -Wno-psabi)
add_link_options(-fsanitize=address,undefined)

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
pkg_check_modules(KDL REQUIRED IMPORTED_TARGET orocos-kdl)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pkg_check_modules(YAMLCPP REQUIRED IMPORTED_TARGET yaml-cpp)

file(GLOB FUZZ_SHM_SOURCES CONFIGURE_DEPENDS ${TELEMAND_SOURCE_DIR}/shm/src/*.cpp)
file(GLOB FUZZ_RT_SOURCES CONFIGURE_DEPENDS ${TELEMAND_SOURCE_DIR}/rt/src/*.cpp)
add_library(fuzz_shm STATIC ${FUZZ_SHM_SOURCES})
target_include_directories(fuzz_shm PUBLIC ${TELEMAND_SOURCE_DIR}/shm/include)
target_link_libraries(fuzz_shm PUBLIC Threads::Threads rt)
add_library(fuzz_rt STATIC ${FUZZ_RT_SOURCES})
target_include_directories(fuzz_rt PUBLIC ${TELEMAND_SOURCE_DIR}/rt/include)
target_link_libraries(fuzz_rt PUBLIC fuzz_shm Eigen3::Eigen PkgConfig::KDL PRIVATE PkgConfig::URDFDOM)

# The loader: every daemon source that reads configuration keys (those that exist in this tree).
set(FUZZ_DAEMON_SOURCES)
foreach(f config.cpp config_control.cpp link_config.cpp config_hands.cpp config_mode.cpp calibration.cpp config_writer.cpp events.cpp)
  if(EXISTS ${TELEMAND_SOURCE_DIR}/daemon/src/${f})
    list(APPEND FUZZ_DAEMON_SOURCES ${TELEMAND_SOURCE_DIR}/daemon/src/${f})
  endif()
endforeach()
# The YAML reader and the scenario files (config/reader), and the plugin loader (the backend's
# options check of config.cpp).
file(GLOB FUZZ_READER_SOURCES CONFIGURE_DEPENDS ${TELEMAND_SOURCE_DIR}/config/reader/src/*.cpp)
list(APPEND FUZZ_DAEMON_SOURCES ${FUZZ_READER_SOURCES} ${TELEMAND_SOURCE_DIR}/plugins/src/loader.cpp)
add_library(fuzz_daemon STATIC ${FUZZ_DAEMON_SOURCES})
target_include_directories(fuzz_daemon PUBLIC ${TELEMAND_SOURCE_DIR}/daemon/include
  ${TELEMAND_SOURCE_DIR}/daemon/link/include ${TELEMAND_SOURCE_DIR}/plugins/include
  ${TELEMAND_SOURCE_DIR}/config/reader/include PRIVATE ${TELEMAND_SOURCE_DIR}/daemon/src)
target_link_libraries(fuzz_daemon PUBLIC fuzz_rt PkgConfig::YAMLCPP ${CMAKE_DL_LIBS})

add_executable(fuzz_config ${TELEMAND_SOURCE_DIR}/tests/fuzz/fuzz_config.cpp)
target_compile_definitions(fuzz_config PRIVATE TELEMAND_FUZZ_FILE="${TELEMAND_FUZZ_FILE}")
target_link_options(fuzz_config PRIVATE -fsanitize=fuzzer)
target_link_libraries(fuzz_config PRIVATE fuzz_daemon fuzz_rt)

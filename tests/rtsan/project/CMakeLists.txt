# Stand-alone project: the realtime-context code of rt/ (and shm/) compiled by clang++-22 with
# RealtimeSanitizer, linked into one executable that runs the "cycle cases" of
# tests/rtsan/rtsan_cycles.cpp. Configured and built by tests/rtsan/CMakeLists.txt from the main
# build (ExternalProject); by hand:
#   cmake -S tests/rtsan/project -B build/rtsan -DCMAKE_CXX_COMPILER=clang++-22 \
#         -DTELEMAND_SOURCE_DIR=$PWD && cmake --build build/rtsan && build/rtsan/rtsan_cycles
cmake_minimum_required(VERSION 3.25)
project(telemand_rtsan LANGUAGES CXX)

set(TELEMAND_SOURCE_DIR "" CACHE PATH "Root of the telemand source tree")
if(NOT EXISTS "${TELEMAND_SOURCE_DIR}/shm/include/telemand/shm/realtime.hpp")
  message(FATAL_ERROR "TELEMAND_SOURCE_DIR='${TELEMAND_SOURCE_DIR}' is not the telemand source tree")
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR CMAKE_CXX_COMPILER_VERSION VERSION_LESS 20)
  message(FATAL_ERROR "RealtimeSanitizer needs clang >= 20; got ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
# Same rule as the main build: never -march=native (Debian KDL's Eigen alignment).
add_compile_options(-fsanitize=realtime -fno-omit-frame-pointer -Wall -Wextra -Wno-psabi)
add_link_options(-fsanitize=realtime)

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
pkg_check_modules(KDL REQUIRED IMPORTED_TARGET orocos-kdl)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pkg_check_modules(YAMLCPP REQUIRED IMPORTED_TARGET yaml-cpp)

# The library sources straight from the tree, as the main build globs them; static archives so
# only what the cases reach is linked.
file(GLOB RTSAN_SHM_SOURCES CONFIGURE_DEPENDS ${TELEMAND_SOURCE_DIR}/shm/src/*.cpp)
file(GLOB RTSAN_RT_SOURCES CONFIGURE_DEPENDS ${TELEMAND_SOURCE_DIR}/rt/src/*.cpp)

add_library(rtsan_shm STATIC ${RTSAN_SHM_SOURCES})
target_include_directories(rtsan_shm PUBLIC ${TELEMAND_SOURCE_DIR}/shm/include)
target_link_libraries(rtsan_shm PUBLIC Threads::Threads rt)

add_library(rtsan_rt STATIC ${RTSAN_RT_SOURCES})
target_include_directories(rtsan_rt PUBLIC ${TELEMAND_SOURCE_DIR}/rt/include)
target_link_libraries(rtsan_rt
  PUBLIC rtsan_shm Eigen3::Eigen PkgConfig::KDL
  PRIVATE PkgConfig::URDFDOM Threads::Threads)

# The daemon's arm cycle (role-neutral cycle, operator and avatar roles, device checks) and the
# plugin loader, no configuration parser or writer: tests/rtsan/rtsan_arms.hpp sets the arms up in
# code. The backend itself is the main build's gcc-built libtelemand_sim_ode.so, loaded at run time
# from TELEMAND_PLUGIN_DIR.
set(TELEMAND_PLUGIN_DIR "" CACHE PATH "Directory of the main build's backend plugins")
add_library(rtsan_daemon STATIC
  ${TELEMAND_SOURCE_DIR}/plugins/src/loader.cpp
  ${TELEMAND_SOURCE_DIR}/daemon/src/arm_cycle.cpp
  ${TELEMAND_SOURCE_DIR}/daemon/src/cycle_stages.cpp
  ${TELEMAND_SOURCE_DIR}/daemon/src/operator_arm.cpp
  ${TELEMAND_SOURCE_DIR}/daemon/src/avatar_arm.cpp
  ${TELEMAND_SOURCE_DIR}/daemon/src/tracking_error.cpp
  ${TELEMAND_SOURCE_DIR}/daemon/src/device_checks.cpp)
target_include_directories(rtsan_daemon PUBLIC ${TELEMAND_SOURCE_DIR}/plugins/include
  ${TELEMAND_SOURCE_DIR}/daemon/include ${TELEMAND_SOURCE_DIR}/daemon/link/include)
target_link_libraries(rtsan_daemon PUBLIC rtsan_rt ${CMAKE_DL_LIBS})

add_executable(rtsan_cycles ${TELEMAND_SOURCE_DIR}/tests/rtsan/rtsan_cycles.cpp)
target_include_directories(rtsan_cycles PRIVATE ${TELEMAND_SOURCE_DIR}/tests ${TELEMAND_SOURCE_DIR}/plugins/rdt_ft/include)
target_compile_definitions(rtsan_cycles PRIVATE TELEMAND_SOURCE_DIR="${TELEMAND_SOURCE_DIR}"
  TELEMAND_PLUGIN_DIR="${TELEMAND_PLUGIN_DIR}")
# yaml-cpp: the harness writes the backend options it hands the plugin (tests/rtsan/rtsan_arms.hpp).
target_link_libraries(rtsan_cycles PRIVATE rtsan_daemon rtsan_rt PkgConfig::YAMLCPP)

cmake_minimum_required(VERSION 3.25)
project(telemand VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(TELEMAND_WERROR "Treat warnings as errors (on in CI)" OFF)
option(TELEMAND_BUILD_TESTS "Build tests and benchmarks" ON)

# Never -march=native: Debian's KDL is built with 16-byte Eigen alignment (see docs/ARCHITECTURE.md).
add_compile_options(-Wall -Wextra -Wpedantic -Wno-psabi)
if(TELEMAND_WERROR)
  add_compile_options(-Werror)
endif()

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
pkg_check_modules(KDL REQUIRED IMPORTED_TARGET orocos-kdl)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
pkg_check_modules(YAMLCPP REQUIRED IMPORTED_TARGET yaml-cpp)

# Where plugins are looked up by default: the build tree while developing, the install dir after install.
set(TELEMAND_PLUGIN_INSTALL_DIR "${CMAKE_INSTALL_FULL_LIBDIR}/telemand/plugins")
set(TELEMAND_BUILD_PLUGIN_DIR "${CMAKE_BINARY_DIR}/plugins")
set(TELEMAND_SOURCE_CONFIG_DIR "${CMAKE_SOURCE_DIR}/config")

add_subdirectory(shm)
add_subdirectory(config)
add_subdirectory(rt)
add_subdirectory(plugins)
add_subdirectory(daemon)
add_subdirectory(tools)
# The backend SDK: ABI header, CMake package, pkg-config file (cmake/sdk.cmake, docs/backends.md).
include(cmake/sdk.cmake)

# Install (`make install`, or `cmake --install build --prefix P`; docs/service.md): binaries to
# P/bin and the sim plugin to P/lib/telemand/plugins (install() lines of their folders), here the
# default configuration with its URDFs and scenarios (P/share/telemand), the documentation and
# the systemd unit. The unit is rendered at install time so that it names the prefix actually
# installed to (--prefix overrides the configured one). Everything is COMPONENT telemand.
install(FILES config/telemand.yaml DESTINATION ${CMAKE_INSTALL_DATADIR}/telemand COMPONENT telemand)
install(DIRECTORY config/urdf config/scenarios DESTINATION ${CMAKE_INSTALL_DATADIR}/telemand COMPONENT telemand)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT telemand FILES_MATCHING PATTERN "*.md")
install(CODE "
  set(TELEMAND_UNIT_BINDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}\")
  set(TELEMAND_UNIT_DATADIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/telemand\")
  set(TELEMAND_UNIT_DOCDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DOCDIR}\")
  configure_file(\"${CMAKE_SOURCE_DIR}/config/telemand.service.in\" \"${CMAKE_BINARY_DIR}/install/telemand.service\" @ONLY)
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\" TYPE FILE
       FILES \"${CMAKE_BINARY_DIR}/install/telemand.service\")
" COMPONENT telemand)
# The Debian package of these components (`make deb`; cmake/deb.cmake, docs/packaging.md).
include(cmake/deb.cmake)

if(TELEMAND_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

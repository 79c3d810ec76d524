# telemandctl: the inspector that attaches read-only to a running telemand's shared memory
# (docs/telemandctl.md). It builds against telemand_shm alone: every type and name that crosses
# the process boundary (records, event codes, ring names, the JSON writer) lives in shm. MCAP
# chunks are compressed with Debian's libzstd (libzstd-dev); `serve` (the Foxglove WebSocket live
# view) uses Debian's libwebsockets (libwebsockets-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LIBWEBSOCKETS REQUIRED IMPORTED_TARGET libwebsockets)
file(GLOB TELEMANDCTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(telemandctl ${TELEMANDCTL_SOURCES})
target_link_libraries(telemandctl PRIVATE telemand_shm telemand_eval Threads::Threads PkgConfig::ZSTD PkgConfig::LIBWEBSOCKETS)
target_compile_definitions(telemandctl PRIVATE TELEMAND_VERSION_STRING="${PROJECT_VERSION}")
install(TARGETS telemandctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT telemand)
# The encoding measurement of docs/recording.md (not a test, not installed): the channel module on
# real ArmSample records of a running instance, CDR against JSON.
add_executable(bench_mcap_encoding bench/bench_mcap_encoding.cpp src/channels.cpp src/common.cpp src/record_types.cpp)
target_include_directories(bench_mcap_encoding PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(bench_mcap_encoding PRIVATE telemand_shm PkgConfig::ZSTD)

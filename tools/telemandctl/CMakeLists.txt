# telemandctl: the inspector that attaches read-only to a running telemand's shared memory
# (docs/telemandctl.md). It builds against telemand_shm alone: every type and name that crosses
# the process boundary (records, event codes, ring names, the JSON writer) lives in shm. MCAP
# chunks are compressed with Debian's libzstd (libzstd-dev); `serve` (the Foxglove WebSocket live
# view) uses Debian's libwebsockets (libwebsockets-dev).
find_package(PkgConfig REQUIRED)
# GLOBAL: the daemon links telemand_recording (and so libzstd) from its own directory.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET GLOBAL libzstd)
pkg_check_modules(LIBWEBSOCKETS REQUIRED IMPORTED_TARGET libwebsockets)
# telemand_recording: the channel module (channels.*: a channel per ring, ros2msg/CDR and JSON
# schemas and messages, from the field visitors fields.hpp/layout_fields.hpp), the MCAP writer
# (mcap_writer.*), the CSV record types and the shared helpers they use (common.*). telemandctl
# (record --format mcap, serve) and the daemon's flight recorder (daemon/src/flight_recorder.cpp)
# both link it, so their files carry the same channels and schemas.
set(TELEMAND_RECORDING_SOURCES src/channels.cpp src/mcap_writer.cpp src/record_types.cpp src/common.cpp)
add_library(telemand_recording STATIC ${TELEMAND_RECORDING_SOURCES})
target_include_directories(telemand_recording PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
target_link_libraries(telemand_recording PUBLIC telemand_shm PkgConfig::ZSTD)
file(GLOB TELEMANDCTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(TRANSFORM TELEMAND_RECORDING_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
list(REMOVE_ITEM TELEMANDCTL_SOURCES ${TELEMAND_RECORDING_SOURCES})
add_executable(telemandctl ${TELEMANDCTL_SOURCES})
target_link_libraries(telemandctl PRIVATE telemand_recording telemand_shm telemand_eval Threads::Threads PkgConfig::LIBWEBSOCKETS)
target_compile_definitions(telemandctl PRIVATE TELEMAND_VERSION_STRING="${PROJECT_VERSION}")
install(TARGETS telemandctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT telemand)
# The encoding measurement of docs/recording.md (not a test, not installed): the channel module on
# real ArmSample records of a running instance, CDR against JSON.
add_executable(bench_mcap_encoding bench/bench_mcap_encoding.cpp)
target_link_libraries(bench_mcap_encoding PRIVATE telemand_recording)

# telemandctl: the inspector that attaches read-only to a running telemand's shared memory
# (docs/telemandctl.md). No dependencies beyond telemand_shm.
file(GLOB TELEMANDCTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(telemandctl ${TELEMANDCTL_SOURCES})
target_link_libraries(telemandctl PRIVATE telemand_shm Threads::Threads)
# The "link" ring's record (telemand/link/link_quality.hpp, header-only for its readers).
target_include_directories(telemandctl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../daemon/link/include)
# Event code names (shm::Event::code) come from the daemon's table; it is self-contained, so it
# is compiled in directly rather than linking the whole daemon library.
set(TELEMANDCTL_EVENT_NAMES ${CMAKE_CURRENT_SOURCE_DIR}/../../daemon/src/events.cpp)
if(EXISTS ${TELEMANDCTL_EVENT_NAMES})
  target_sources(telemandctl PRIVATE ${TELEMANDCTL_EVENT_NAMES})
  target_include_directories(telemandctl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../daemon/include)
  target_compile_definitions(telemandctl PRIVATE TELEMANDCTL_HAVE_EVENT_NAMES=1)
endif()
install(TARGETS telemandctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT telemand)

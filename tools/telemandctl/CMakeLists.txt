# telemandctl: the inspector that attaches read-only to a running telemand's shared memory
# (docs/telemandctl.md). No dependencies beyond telemand_shm.
file(GLOB TELEMANDCTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(telemandctl ${TELEMANDCTL_SOURCES})
target_link_libraries(telemandctl PRIVATE telemand_shm)
install(TARGETS telemandctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# telemand_shm: shared-memory segment, rings, record layouts. Every .cpp in src/.
file(GLOB TELEMAND_SHM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(telemand_shm STATIC ${TELEMAND_SHM_SOURCES})
target_include_directories(telemand_shm PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(telemand_shm PUBLIC Threads::Threads rt)

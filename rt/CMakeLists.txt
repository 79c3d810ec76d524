# telemand_rt: real-time core (scheduler, clocks, models, filters, controllers). Every .cpp in src/.
file(GLOB TELEMAND_RT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(telemand_rt STATIC ${TELEMAND_RT_SOURCES})
target_include_directories(telemand_rt PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(telemand_rt
  PUBLIC telemand_shm Eigen3::Eigen PkgConfig::KDL
  PRIVATE PkgConfig::URDFDOM Threads::Threads)

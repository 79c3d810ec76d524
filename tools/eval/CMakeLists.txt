# telemand_eval: the evaluation metrics of recorded runs (docs/metrics.md), pure functions, no
# dependency beyond the standard library (telemandctl links it).
add_library(telemand_eval STATIC src/metrics.cpp)
target_include_directories(telemand_eval PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)

# Every tests/shm/test_*.cpp is one GoogleTest executable.
file(GLOB TELEMAND_TESTS_shm CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TELEMAND_TESTS_shm})
  get_filename_component(stem ${src} NAME_WE)
  telemand_add_gtest(shm_${stem} SOURCES ${src} LIBS telemand_shm LABELS shm)
endforeach()

# ThreadSanitizer build of the shm sources plus the multi-thread ring stress test. Added
# explicitly (its source is not test_*.cpp) and with a plain main(): the system gtest is not
# TSan-instrumented. -Wno-tsan: TSan does not model std::atomic_thread_fence (GCC warns); every
# shared ring word is accessed atomically, so TSan still checks that no plain access races, and
# the per-record checksums check that the fence-ordered seqlock never accepts a torn copy.
get_target_property(TELEMAND_SHM_TSAN_SOURCES telemand_shm SOURCES)
add_executable(shm_test_ring_tsan ring_tsan_stress.cpp ${TELEMAND_SHM_TSAN_SOURCES})
target_include_directories(shm_test_ring_tsan PRIVATE ${CMAKE_SOURCE_DIR}/shm/include ${CMAKE_SOURCE_DIR}/tests)
target_compile_options(shm_test_ring_tsan PRIVATE -O1 -g -fsanitize=thread -Wno-tsan)
target_link_options(shm_test_ring_tsan PRIVATE -fsanitize=thread)
target_link_libraries(shm_test_ring_tsan PRIVATE Threads::Threads rt)
add_test(NAME shm_test_ring_tsan COMMAND shm_test_ring_tsan)
set_tests_properties(shm_test_ring_tsan PROPERTIES
  ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1"
  LABELS "shm;tsan"
  TIMEOUT 600)

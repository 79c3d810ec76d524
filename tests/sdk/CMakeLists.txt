# The backend SDK end to end (tests/sdk/test_sdk.sh): install into a temporary prefix, build
# examples/minimal_backend against it with find_package(telemand) and with pkg-config, drive the
# plugin through the ABI against the closed-form solution of q'' = tau - d q', run the installed
# daemon with it, and run telemand-backend-check (conformance on the example, the F_ext sign on
# sim_ode and on a wrapper that reverses it).
# libtelemand_negate_ext.so: sim_ode with F_ext_root and tau_ext negated (the libfranka mistake).
add_library(telemand_negate_ext MODULE negate_ext.cpp)
set_target_properties(telemand_negate_ext PROPERTIES PREFIX "lib" OUTPUT_NAME telemand_negate_ext
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} CXX_VISIBILITY_PRESET hidden)
target_include_directories(telemand_negate_ext PRIVATE ${CMAKE_SOURCE_DIR}/plugins/include)
target_compile_definitions(telemand_negate_ext PRIVATE TM_NEGATE_INNER="$<TARGET_FILE:telemand_sim_ode>")
target_link_libraries(telemand_negate_ext PRIVATE ${CMAKE_DL_LIBS})
add_dependencies(telemand_negate_ext telemand_sim_ode)

add_test(NAME sdk_install_build_run
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_sdk.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR} ${CMAKE_COMMAND}
    $<TARGET_FILE:telemand_negate_ext>)
set_tests_properties(sdk_install_build_run PROPERTIES LABELS "sdk" TIMEOUT 900
  RESOURCE_LOCK telemand_build_install)  # one cmake --install of the tree at a time (tests/tools)

# The example built in-tree from the same source (C99), and the daemon's runtime driving it in
# lockstep: every published sample against the closed-form step (test_minimal_runtime.cpp).
add_library(telemand_minimal_intree MODULE ${CMAKE_SOURCE_DIR}/examples/minimal_backend/minimal_backend.c)
set_target_properties(telemand_minimal_intree PROPERTIES PREFIX "lib" OUTPUT_NAME telemand_minimal
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
  C_VISIBILITY_PRESET hidden)
target_link_libraries(telemand_minimal_intree PRIVATE telemand_backend_abi m)
target_link_options(telemand_minimal_intree PRIVATE "LINKER:--no-undefined")
telemand_add_gtest(sdk_test_minimal_runtime SOURCES test_minimal_runtime.cpp LIBS telemand_daemon_lib LABELS sdk)
target_compile_definitions(sdk_test_minimal_runtime PRIVATE TM_MINIMAL_PLUGIN="$<TARGET_FILE:telemand_minimal_intree>")
add_dependencies(sdk_test_minimal_runtime telemand_minimal_intree)

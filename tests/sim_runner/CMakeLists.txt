# Tests of travexplorer-sim (apps/sim). The files are named *_tests.cpp so the
# generic glob in tests/CMakeLists.txt does not pick them up: they need the
# simulator and the runner library, which exist only with the apps and the sim.
if(NOT TARGET travexplorer_sim_runner OR NOT TARGET travexplorer-sim)
  return()
endif()

# Results, summaries, shards (no simulator runs).
add_executable(test_sim_runner_results results_tests.cpp)
target_link_libraries(test_sim_runner_results PRIVATE travexplorer_sim_runner travexplorer_warnings
                      GTest::gtest GTest::gtest_main)
set_target_properties(test_sim_runner_results PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gtest_discover_tests(test_sim_runner_results DISCOVERY_MODE PRE_TEST
                     WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# The binary end to end on a tiny generated two-floor building: bad input,
# determinism across --jobs, --resume after a kill, shards + merge, pictures.
add_executable(test_sim_runner_cli runner_cli_tests.cpp)
target_link_libraries(test_sim_runner_cli PRIVATE travexplorer_sim_runner travexplorer_warnings
                      GTest::gtest GTest::gtest_main)
add_dependencies(test_sim_runner_cli travexplorer-sim)
target_compile_definitions(test_sim_runner_cli PRIVATE
  TRAVEXPLORER_SIM_EXE="$<TARGET_FILE:travexplorer-sim>"
  TRAVEXPLORER_SIM_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/cli_work")
set_target_properties(test_sim_runner_cli PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gtest_discover_tests(test_sim_runner_cli DISCOVERY_MODE PRE_TEST
                     WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                     PROPERTIES TIMEOUT 600)

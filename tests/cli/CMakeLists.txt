# The bad-input suite of issue 10 (bad_input_tests.cpp): travexplorer-atsp,
# travexplorer-plan and travexplorer-sim on malformed and hostile inputs.
# Named *_tests.cpp so the generic glob of tests/CMakeLists.txt skips it: it
# needs all three executables (apps + simulator).
if(NOT TARGET travexplorer-atsp OR NOT TARGET travexplorer-plan OR NOT TARGET travexplorer-sim)
  return()
endif()
find_package(ZLIB REQUIRED)
find_package(nlohmann_json REQUIRED)
add_executable(test_cli_bad_input bad_input_tests.cpp)
target_link_libraries(test_cli_bad_input PRIVATE travexplorer_test_support travexplorer_warnings
                      nlohmann_json::nlohmann_json ZLIB::ZLIB GTest::gtest GTest::gtest_main)
add_dependencies(test_cli_bad_input travexplorer-atsp travexplorer-plan travexplorer-sim)
target_compile_definitions(test_cli_bad_input PRIVATE
  TRAVEXPLORER_ATSP_EXE="$<TARGET_FILE:travexplorer-atsp>"
  TRAVEXPLORER_PLAN_EXE="$<TARGET_FILE:travexplorer-plan>"
  TRAVEXPLORER_SIM_EXE="$<TARGET_FILE:travexplorer-sim>"
  TRAVEXPLORER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TRAVEXPLORER_CLI_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/cli_work")
set_target_properties(test_cli_bad_input PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gtest_discover_tests(test_cli_bad_input DISCOVERY_MODE PRE_TEST
                     WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                     PROPERTIES TIMEOUT 900 LABELS cli)

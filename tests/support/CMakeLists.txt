# Test-only helpers shared by the tests and the benchmarks: pinned component
# configs, slow reference definitions and the bundled TSPLIB data
# (tests/data/tsplib). Header-only, not installed. The synthetic box worlds
# they run on are in travexplorer::sim (sim/box_world.hpp).
add_library(travexplorer_test_support INTERFACE)
target_include_directories(travexplorer_test_support INTERFACE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(travexplorer_test_support INTERFACE travexplorer::travexplorer travexplorer::sim)
target_compile_definitions(travexplorer_test_support INTERFACE
  TRAVEXPLORER_TSPLIB_DIR="${PROJECT_SOURCE_DIR}/tests/data/tsplib")

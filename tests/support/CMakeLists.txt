# Synthetic worlds with known answers (boxes -> occupancy, analytic depth
# rendering), shared by the tests and the benchmarks. Not installed.
file(GLOB support_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(travexplorer_test_support STATIC ${support_sources})
target_include_directories(travexplorer_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(travexplorer_test_support PUBLIC travexplorer::travexplorer PRIVATE travexplorer_warnings)

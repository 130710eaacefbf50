find_package(benchmark REQUIRED)
# One binary per file: benchmarks/bench_<name>.cpp -> build/benchmarks/bench_<name>.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE travexplorer::travexplorer travexplorer_warnings
                        benchmark::benchmark travexplorer_test_support ${OCTOMAP_LIBRARIES})
  target_include_directories(${name} SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/benchmarks)
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/extra.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/extra.cmake)  # per-benchmark extra links
endif()

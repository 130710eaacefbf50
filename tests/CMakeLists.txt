find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per module folder: tests/<module>/*_test.cpp -> test_<module>.
file(GLOB module_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${module_dirs})
  get_filename_component(module ${dir} NAME)
  if(NOT IS_DIRECTORY ${dir} OR module STREQUAL "support")
    continue()
  endif()
  file(GLOB test_sources CONFIGURE_DEPENDS ${dir}/*_test.cpp)
  if(NOT test_sources)
    continue()
  endif()
  if(module STREQUAL "sim" AND NOT TARGET travexplorer_sim)
    continue()
  endif()
  add_executable(test_${module} ${test_sources})
  target_link_libraries(test_${module} PRIVATE travexplorer_test_support travexplorer_warnings
                        GTest::gtest GTest::gtest_main)
  if(EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})  # module-specific extra links or data
  endif()
  target_compile_definitions(test_${module} PRIVATE
    TRAVEXPLORER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TRAVEXPLORER_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  gtest_discover_tests(test_${module} DISCOVERY_MODE PRE_TEST
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()

# The installed package works for a consumer: install to a temporary prefix,
# then configure and build tests/find_package/ against it.
add_test(NAME find_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/find_package_work
    -P ${CMAKE_CURRENT_SOURCE_DIR}/find_package/run.cmake)

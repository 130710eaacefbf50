find_package(GTest REQUIRED)
find_package(nlohmann_json REQUIRED)
include(GoogleTest)

# One test binary per file: tests/<module>/<name>_test.cpp -> test_<name>,
# so a module's tests build and fail independently.
file(GLOB module_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${module_dirs})
  get_filename_component(module ${dir} NAME)
  if(NOT IS_DIRECTORY ${dir} OR module STREQUAL "support" OR module STREQUAL "find_package")
    continue()
  endif()
  file(GLOB test_sources CONFIGURE_DEPENDS ${dir}/*_test.cpp)
  foreach(src ${test_sources})
    get_filename_component(name ${src} NAME_WE)
    string(REGEX REPLACE "_test$" "" name ${name})
    set(target test_${name})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE travexplorer_test_support travexplorer_warnings
                          GTest::gtest GTest::gtest_main ${OCTOMAP_LIBRARIES})
    target_include_directories(${target} SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
    if(module STREQUAL "sim")
      target_link_libraries(${target} PRIVATE nlohmann_json::nlohmann_json)  # reads the generator JSON
    endif()
    target_compile_definitions(${target} PRIVATE TRAVEXPLORER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
    gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST
                         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endforeach()
  if(EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})  # module-specific extra links, data or CLI tests
  endif()
endforeach()

# The installed package works for a consumer: install to a temporary prefix,
# then configure and build tests/find_package/ against it.
add_test(NAME find_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/find_package_work
    -P ${CMAKE_CURRENT_SOURCE_DIR}/find_package/run.cmake)
set_tests_properties(find_package_consumer PROPERTIES LABELS package)

# The library alone (tests, benchmarks, apps and simulator off) configures and
# builds, and apps without the simulator configure. Recompiles the library:
# not in the sanitizer and fuzz trees, whose flags it would not carry.
if(NOT TRAVEXPLORER_SANITIZE AND NOT TRAVEXPLORER_FUZZ)
  include(ProcessorCount)
  ProcessorCount(library_only_jobs)
  add_test(NAME library_only_build
    COMMAND ${CMAKE_COMMAND}
      -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/library_only
      -DC_COMPILER=${CMAKE_C_COMPILER} -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
      -DBUILD_TYPE=${CMAKE_BUILD_TYPE} "-DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}" -DJOBS=${library_only_jobs}
      "-DPYTHON=${PYTHON_EXECUTABLE}"
      -P ${CMAKE_CURRENT_SOURCE_DIR}/library_only/run.cmake)
  set_tests_properties(library_only_build PROPERTIES LABELS package TIMEOUT 1800)
endif()

# The README's main job (the mapping demo) runs and maps every tread.
if(TARGET travexplorer-demo)
  add_test(NAME demo_maps_every_tread
    COMMAND $<TARGET_FILE:travexplorer-demo> --out ${CMAKE_CURRENT_BINARY_DIR}/demo_out)
  set_tests_properties(demo_maps_every_tread PROPERTIES
    PASS_REGULAR_EXPRESSION "treads traversable 18/18"
    FAIL_REGULAR_EXPRESSION "travexplorer-demo:")
endif()

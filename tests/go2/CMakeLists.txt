# travexplorer-go2 tests: plain C++ safety logic, the DDS loopback and (when
# the ROS tools are there) the closed loop, watchdog and malformed-input tests
# through a roscore of their own on loopback.
if(NOT TARGET travexplorer_go2)
  return()  # apps/go2 was skipped (no ROS 1 or Cyclone DDS)
endif()
find_package(nlohmann_json REQUIRED)
find_package(CycloneDDS REQUIRED)  # imported targets are directory-scoped

foreach(name safety dds)
  add_executable(test_go2_${name} ${name}_tests.cpp)
  target_link_libraries(test_go2_${name} PRIVATE travexplorer_go2 travexplorer_warnings
                        nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_go2_${name} PRIVATE TRAVEXPLORER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(test_go2_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  gtest_discover_tests(test_go2_${name} DISCOVERY_MODE PRE_TEST
                       TEST_PREFIX "go2." WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} PROPERTIES TIMEOUT 60)
endforeach()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ros_tests.cpp AND TARGET travexplorer-go2-simbridge
   AND TARGET travexplorer-simdata)
  add_executable(test_go2_ros ros_tests.cpp)
  # C++17 like ros_port.cpp: ROS 1 message headers do not compile as C++20.
  set_target_properties(test_go2_ros PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
  # The DDS peer of DdsThroughTheNode uses the idlc-generated C types directly.
  target_link_libraries(test_go2_ros PRIVATE travexplorer_go2_rosport travexplorer_go2_idl CycloneDDS::ddsc
                        travexplorer_warnings nlohmann_json::nlohmann_json GTest::gtest)
  target_compile_definitions(test_go2_ros PRIVATE
    TRAVEXPLORER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GO2_NODE_EXE="$<TARGET_FILE:travexplorer-go2>"
    GO2_BRIDGE_EXE="$<TARGET_FILE:travexplorer-go2-simbridge>"
    GO2_SIMDATA_EXE="$<TARGET_FILE:travexplorer-simdata>"
    GO2_TEST_SET_DIR="${CMAKE_CURRENT_BINARY_DIR}/go2_set")
  add_dependencies(test_go2_ros travexplorer-go2 travexplorer-go2-simbridge travexplorer-simdata)
  set_target_properties(test_go2_ros PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  # Every test runs by default (the closed loop runs in lock-step on
  # simulated time, docs/go2.md); -DTRAVEXPLORER_SKIP_GO2_CLOSED_LOOP=ON
  # leaves the closed loop out.
  option(TRAVEXPLORER_SKIP_GO2_CLOSED_LOOP "Leave the go2 closed-loop test through ROS out" OFF)
  set(go2_ros_filter "*")
  if(TRAVEXPLORER_SKIP_GO2_CLOSED_LOOP)
    set(go2_ros_filter "-*ClosedLoop*")
  endif()
  gtest_discover_tests(test_go2_ros DISCOVERY_MODE PRE_TEST TEST_FILTER ${go2_ros_filter}
                       TEST_PREFIX "go2." WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
endif()

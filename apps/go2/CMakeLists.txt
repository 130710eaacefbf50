# travexplorer-go2: the robot runner on ROS 1 and the Go2's native DDS, plus
# the simulator bridge node the CI closed loop runs against. ROS and DDS stay
# here: the core library never sees them. Without ROS 1 or Cyclone DDS the
# rest of the project builds and this folder is skipped.
# We are not a catkin workspace: without this, finding the ROS packages makes
# catkin install its workspace files (setup.bash, _setup_util.py, ...) into
# the configure-time CMAKE_INSTALL_PREFIX, whatever `cmake --install --prefix`
# says (tests/find_package/run.cmake checks the install manifest).
set(CATKIN_INSTALL_INTO_PREFIX_ROOT FALSE)
set(TRAVEXPLORER_GO2_ROS_PACKAGES roscpp std_msgs sensor_msgs nav_msgs geometry_msgs
    visualization_msgs tf2 tf2_ros tf2_msgs)
set(_go2_missing "")
foreach(pkg ${TRAVEXPLORER_GO2_ROS_PACKAGES})
  find_package(${pkg} QUIET)
  if(NOT ${pkg}_FOUND)
    list(APPEND _go2_missing ${pkg})
  endif()
endforeach()
find_package(CycloneDDS QUIET)
if(NOT CycloneDDS_FOUND)
  list(APPEND _go2_missing CycloneDDS)
endif()
find_package(yaml-cpp QUIET)
find_package(nlohmann_json QUIET)
find_package(CLI11 CONFIG QUIET)
if(NOT yaml-cpp_FOUND)
  list(APPEND _go2_missing yaml-cpp)
endif()
if(NOT CLI11_FOUND)
  list(APPEND _go2_missing CLI11)
endif()
if(_go2_missing)
  message(STATUS "travexplorer-go2: skipped (missing: ${_go2_missing}; "
                 "ROS 1 needs -DPYTHON_EXECUTABLE=/usr/bin/python3)")
  set(TRAVEXPLORER_GO2_ENABLED OFF CACHE INTERNAL "")
  return()
endif()
set(TRAVEXPLORER_GO2_ENABLED ON CACHE INTERNAL "")

set(_go2_ros_includes "")
set(_go2_ros_libraries "")
foreach(pkg ${TRAVEXPLORER_GO2_ROS_PACKAGES})
  list(APPEND _go2_ros_includes ${${pkg}_INCLUDE_DIRS})
  list(APPEND _go2_ros_libraries ${${pkg}_LIBRARIES})
endforeach()
list(REMOVE_DUPLICATES _go2_ros_includes)

# The Unitree IDL types, compiled to C by idlc.
idlc_generate(TARGET travexplorer_go2_idl
  FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/unitree_api.idl ${CMAKE_CURRENT_SOURCE_DIR}/idl/unitree_go.idl)

# Plain C++ logic (no ROS): safety, limits, input checks, config, the
# discrete fallback and the DDS client.
add_library(travexplorer_go2 STATIC
  config.cpp discrete_executor.cpp dds_sport.cpp image_input.cpp safety.cpp)
target_include_directories(travexplorer_go2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(travexplorer_go2
  PUBLIC travexplorer::travexplorer travexplorer_go2_idl CycloneDDS::ddsc
  PRIVATE travexplorer_warnings yaml-cpp)

# Every ROS call, behind plain C++17 types (ros_port.hpp): ROS 1's message
# headers do not compile as C++20, the travexplorer headers need C++20.
add_library(travexplorer_go2_rosport STATIC ros_port.cpp)
set_target_properties(travexplorer_go2_rosport PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_include_directories(travexplorer_go2_rosport PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(travexplorer_go2_rosport SYSTEM PUBLIC ${_go2_ros_includes})
target_link_libraries(travexplorer_go2_rosport PUBLIC ${_go2_ros_libraries} PRIVATE travexplorer_warnings)

# The runner's node logic (C++20, no ROS headers), shared by the runner and the tests.
add_library(travexplorer_go2_node STATIC node.cpp markers.cpp)
target_link_libraries(travexplorer_go2_node
  PUBLIC travexplorer_go2 travexplorer_go2_rosport
  PRIVATE travexplorer_warnings nlohmann_json::nlohmann_json)

add_executable(travexplorer-go2 main.cpp)
target_link_libraries(travexplorer-go2 PRIVATE travexplorer_go2_node travexplorer_warnings CLI11::CLI11)
install(TARGETS travexplorer-go2 RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(TARGET travexplorer_sim)
  add_executable(travexplorer-go2-simbridge simbridge.cpp)
  target_link_libraries(travexplorer-go2-simbridge PRIVATE
    travexplorer_go2 travexplorer_go2_rosport travexplorer::sim travexplorer_warnings CLI11::CLI11
    nlohmann_json::nlohmann_json)
  target_compile_definitions(travexplorer-go2-simbridge PRIVATE
    TRAVEXPLORER_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  install(TARGETS travexplorer-go2-simbridge RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# A ROS package view of the build for roslaunch: <build>/ros/travexplorer_go2
# with package.xml, launch/, rviz/, config/ and links to the executables
# (export ROS_PACKAGE_PATH=<build>/ros; docs/go2.md).
set(_go2_pkg ${PROJECT_BINARY_DIR}/ros/travexplorer_go2)
configure_file(package.xml.in ${_go2_pkg}/package.xml @ONLY)
file(COPY launch rviz DESTINATION ${_go2_pkg})
file(COPY ${PROJECT_SOURCE_DIR}/data/configs/go2.yaml DESTINATION ${_go2_pkg}/config)
add_custom_command(TARGET travexplorer-go2 POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:travexplorer-go2> ${_go2_pkg}/travexplorer-go2)
if(TARGET travexplorer-go2-simbridge)
  add_custom_command(TARGET travexplorer-go2-simbridge POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:travexplorer-go2-simbridge>
            ${_go2_pkg}/travexplorer-go2-simbridge)
endif()
install(FILES ${PROJECT_SOURCE_DIR}/data/configs/go2.yaml DESTINATION ${CMAKE_INSTALL_DATADIR}/travexplorer_go2/config)
install(DIRECTORY launch rviz DESTINATION ${CMAKE_INSTALL_DATADIR}/travexplorer_go2)

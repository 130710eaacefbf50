cmake_minimum_required(VERSION 3.22)
project(travexplorer VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Cross-floor object search for legged robots over 3-D traversable space")

set(TRAVEXPLORER_IS_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(TRAVEXPLORER_IS_TOP_LEVEL ON)
endif()

option(TRAVEXPLORER_BUILD_TESTS "Build the unit tests" ${TRAVEXPLORER_IS_TOP_LEVEL})
option(TRAVEXPLORER_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ${TRAVEXPLORER_IS_TOP_LEVEL})
option(TRAVEXPLORER_BUILD_APPS "Build the executables in apps/" ${TRAVEXPLORER_IS_TOP_LEVEL})
option(TRAVEXPLORER_BUILD_SIM "Build the simulator library travexplorer::sim" ${TRAVEXPLORER_IS_TOP_LEVEL})
option(TRAVEXPLORER_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# Declared before anything defines a library: catkin (apps/go2) declares the
# same option ON, which would otherwise make the first configure static and
# every later one shared.
option(BUILD_SHARED_LIBS "Build travexplorer as shared libraries" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

add_library(travexplorer_warnings INTERFACE)
target_compile_options(travexplorer_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wno-missing-field-initializers>)
if(TRAVEXPLORER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(octomap REQUIRED)
find_package(Threads REQUIRED)

# The core library: header-heavy, with the heavy non-template code in src/.
file(GLOB TRAVEXPLORER_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/src/core/*.cpp
  ${PROJECT_SOURCE_DIR}/src/map/*.cpp
  ${PROJECT_SOURCE_DIR}/src/frontier/*.cpp
  ${PROJECT_SOURCE_DIR}/src/semantics/*.cpp
  ${PROJECT_SOURCE_DIR}/src/planning/*.cpp
  ${PROJECT_SOURCE_DIR}/src/explorer/*.cpp)
add_library(travexplorer ${TRAVEXPLORER_SOURCES})
add_library(travexplorer::travexplorer ALIAS travexplorer)
target_include_directories(travexplorer PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(travexplorer
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE travexplorer_warnings ${OCTOMAP_LIBRARIES}
          cpp-httplib jpeg  # model-server clients (Debian's compiled cpp-httplib, libjpeg)
          yaml-cpp          # explorer config files
          nlopt fcl ccd cholmod)  # BSplineOptimizer: L-BFGS, body collision, banded fit
target_include_directories(travexplorer SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS} /usr/include/suitesparse)
target_compile_features(travexplorer PUBLIC cxx_std_20)
set_target_properties(travexplorer PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0)
if(TRAVEXPLORER_SANITIZE)
  # An instrumented library needs the sanitizer runtimes in whatever links it,
  # also a find_package(travexplorer) consumer of the installed package.
  target_link_options(travexplorer INTERFACE -fsanitize=address,undefined)
endif()

if(TRAVEXPLORER_BUILD_SIM AND EXISTS ${PROJECT_SOURCE_DIR}/src/sim)
  add_subdirectory(src/sim)
endif()
if(TRAVEXPLORER_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(TRAVEXPLORER_BUILD_TESTS OR TRAVEXPLORER_BUILD_BENCHMARKS)
  if(NOT TARGET travexplorer_sim)
    message(FATAL_ERROR "TRAVEXPLORER_BUILD_TESTS and TRAVEXPLORER_BUILD_BENCHMARKS need "
                        "TRAVEXPLORER_BUILD_SIM=ON: the tests' and benchmarks' box worlds are in travexplorer::sim")
  endif()
  add_subdirectory(tests/support)  # configs and reference definitions shared by tests and benchmarks
endif()
if(TRAVEXPLORER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TRAVEXPLORER_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# Installation and the exported package, so robot software can
# find_package(travexplorer) and link travexplorer::travexplorer and, when the
# simulator was built, travexplorer::sim (component "sim").
set(TRAVEXPLORER_EXPORTED_TARGETS travexplorer travexplorer_warnings)
set(TRAVEXPLORER_PACKAGE_HAS_SIM OFF)
set(TRAVEXPLORER_SIM_STATIC OFF)
if(TARGET travexplorer_sim)
  list(APPEND TRAVEXPLORER_EXPORTED_TARGETS travexplorer_sim)
  set(TRAVEXPLORER_PACKAGE_HAS_SIM ON)
  get_target_property(sim_type travexplorer_sim TYPE)
  if(sim_type STREQUAL "STATIC_LIBRARY")
    set(TRAVEXPLORER_SIM_STATIC ON)  # its private dependencies are link dependencies of consumers
  endif()
endif()
install(TARGETS ${TRAVEXPLORER_EXPORTED_TARGETS} EXPORT travexplorerTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(TRAVEXPLORER_PACKAGE_HAS_SIM)
  install(DIRECTORY include/travexplorer DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
else()
  install(DIRECTORY include/travexplorer DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN "sim" EXCLUDE)
endif()
install(EXPORT travexplorerTargets NAMESPACE travexplorer::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/travexplorer)
configure_package_config_file(cmake/travexplorerConfig.cmake.in
  ${PROJECT_BINARY_DIR}/travexplorerConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/travexplorer)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/travexplorerConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/travexplorerConfig.cmake
  ${PROJECT_BINARY_DIR}/travexplorerConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/travexplorer)

# The simulator library travexplorer::sim: generated multi-floor buildings, an
# Embree ray-traced RGB-D + instance camera, a Habitat-style agent and the
# analytic box worlds. The core library never depends on it. Installed and
# exported with the core library (find_package(travexplorer COMPONENTS sim)).
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)

file(GLOB TRAVEXPLORER_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(travexplorer_sim ${TRAVEXPLORER_SIM_SOURCES})
add_library(travexplorer::sim ALIAS travexplorer_sim)
set_target_properties(travexplorer_sim PROPERTIES EXPORT_NAME sim VERSION ${PROJECT_VERSION} SOVERSION 0)
target_include_directories(travexplorer_sim PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
if(TARGET assimp::assimp)
  set(TRAVEXPLORER_SIM_ASSIMP assimp::assimp)
else()
  set(TRAVEXPLORER_SIM_ASSIMP ${ASSIMP_LIBRARIES})
endif()
# Embree is public: sim/ray_tracer.hpp includes <embree3/rtcore.h>. No public
# header includes assimp, nlohmann/json or zlib.
target_link_libraries(travexplorer_sim
  PUBLIC travexplorer::travexplorer embree Threads::Threads
  PRIVATE travexplorer_warnings ${TRAVEXPLORER_SIM_ASSIMP} nlohmann_json::nlohmann_json ZLIB::ZLIB)
target_compile_features(travexplorer_sim PUBLIC cxx_std_20)

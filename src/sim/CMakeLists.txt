# The simulator library travexplorer::sim: generated multi-floor buildings, an
# Embree ray-traced RGB-D + instance camera and a Habitat-style agent. The core
# library never depends on it.
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)

file(GLOB TRAVEXPLORER_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(travexplorer_sim ${TRAVEXPLORER_SIM_SOURCES})
add_library(travexplorer::sim ALIAS travexplorer_sim)
target_include_directories(travexplorer_sim PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
if(TARGET assimp::assimp)
  set(TRAVEXPLORER_SIM_ASSIMP assimp::assimp)
else()
  set(TRAVEXPLORER_SIM_ASSIMP ${ASSIMP_LIBRARIES})
endif()
target_link_libraries(travexplorer_sim
  PUBLIC travexplorer::travexplorer embree ${TRAVEXPLORER_SIM_ASSIMP}
         nlohmann_json::nlohmann_json ZLIB::ZLIB Threads::Threads
  PRIVATE travexplorer_warnings)
target_compile_features(travexplorer_sim PUBLIC cxx_std_20)

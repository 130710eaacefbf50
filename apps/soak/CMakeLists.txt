# travexplorer-soak: 5,000 closed-loop steps in the largest bundled building;
# peak RSS and per-step latency per window, bounded memory and no drift.
if(NOT TARGET travexplorer_sim)
  return()  # needs the simulator library (TRAVEXPLORER_BUILD_SIM)
endif()
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
add_executable(travexplorer-soak soak.cpp)
target_link_libraries(travexplorer-soak PRIVATE travexplorer::travexplorer travexplorer::sim
                      nlohmann_json::nlohmann_json CLI11::CLI11 travexplorer_warnings)
target_compile_definitions(travexplorer-soak PRIVATE TRAVEXPLORER_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

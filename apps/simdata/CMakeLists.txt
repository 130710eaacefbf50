# travexplorer-simdata: generates a benchmark set (HM3D-layout scenes plus a
# Habitat ObjectNav episode file) with travexplorer::sim. scripts/generate-data
# runs it with the seeds of the bundled sets in data/benchmark/.
if(NOT TARGET travexplorer_sim)
  return()
endif()
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
add_executable(travexplorer-simdata main.cpp)
target_link_libraries(travexplorer-simdata PRIVATE travexplorer::sim travexplorer_warnings CLI11::CLI11
                      nlohmann_json::nlohmann_json)

# travexplorer-atsp: solve a TSPLIB ATSP/TSP file with the LKH-style solver.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
add_executable(travexplorer-atsp main.cpp)
target_link_libraries(travexplorer-atsp PRIVATE travexplorer::travexplorer travexplorer_warnings
                      CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS travexplorer-atsp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

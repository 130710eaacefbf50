# travexplorer-sim: the episode runner (closed-loop Explorer in the simulator).
# The runner's sources form a small static library so tests can link them.
if(NOT TARGET travexplorer_sim)
  return()  # needs the simulator library (TRAVEXPLORER_BUILD_SIM)
endif()
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)

add_library(travexplorer_sim_runner STATIC
  common.cpp episode.cpp pictures.cpp results.cpp runner.cpp summary.cpp)
target_include_directories(travexplorer_sim_runner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(travexplorer_sim_runner SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(travexplorer_sim_runner
  PUBLIC travexplorer::travexplorer travexplorer::sim nlohmann_json::nlohmann_json
         opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
  PRIVATE travexplorer_warnings)
# Fallback location of the bundled data: the source tree this binary was built from.
target_compile_definitions(travexplorer_sim_runner PRIVATE
  TRAVEXPLORER_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

add_executable(travexplorer-sim main.cpp)
target_link_libraries(travexplorer-sim PRIVATE travexplorer_sim_runner travexplorer_warnings CLI11::CLI11)
install(TARGETS travexplorer-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The bundled benchmark and configs, found at <prefix>/share/travexplorer/data.
if(EXISTS ${PROJECT_SOURCE_DIR}/data/benchmark)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/benchmark DESTINATION ${CMAKE_INSTALL_DATADIR}/travexplorer/data)
endif()
if(EXISTS ${PROJECT_SOURCE_DIR}/data/configs)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/configs DESTINATION ${CMAKE_INSTALL_DATADIR}/travexplorer/data)
endif()

# travexplorer-demo: the mapping demo on a synthetic stair world, the box
# worlds of travexplorer::sim.
if(NOT TARGET travexplorer_sim)
  return()  # needs the simulator library (TRAVEXPLORER_BUILD_SIM)
endif()
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(travexplorer-demo main.cpp)
target_link_libraries(travexplorer-demo PRIVATE travexplorer::travexplorer travexplorer::sim
                      travexplorer_warnings CLI11::CLI11 ${OpenCV_LIBS})
target_include_directories(travexplorer-demo SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

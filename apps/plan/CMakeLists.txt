# travexplorer-plan: 3-D path over a pre-built map (.bt, .ply, .pcd).
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(travexplorer-plan main.cpp)
target_link_libraries(travexplorer-plan PRIVATE travexplorer::travexplorer travexplorer_warnings
                      CLI11::CLI11 nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(travexplorer-plan SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
install(TARGETS travexplorer-plan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# travexplorer-demo: the mapping demo on a synthetic stair world (the main job
# until the episode runner lands). Uses the box worlds of tests/support.
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(travexplorer-demo main.cpp)
target_link_libraries(travexplorer-demo PRIVATE travexplorer::travexplorer travexplorer_test_support
                      travexplorer_warnings CLI11::CLI11 ${OpenCV_LIBS})
target_include_directories(travexplorer-demo SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

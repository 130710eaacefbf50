# The model-server clients use Debian's compiled cpp-httplib and libjpeg;
# list the library first so the static archive's references resolve.
if(TARGET test_model_clients)
  find_package(JPEG REQUIRED)
  target_link_libraries(test_model_clients PRIVATE travexplorer::travexplorer cpp-httplib JPEG::JPEG)
endif()

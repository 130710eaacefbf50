# The model-server client tests run a loopback stub server with cpp-httplib
# themselves; the library links it PRIVATE, which reaches a static build's
# users but not a shared one's.
if(TARGET test_model_clients)
  target_link_libraries(test_model_clients PRIVATE cpp-httplib)
endif()

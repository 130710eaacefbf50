# The model-server clients (src/semantics/model_server_clients.cpp,
# jpeg_codec.cpp) use Debian's compiled cpp-httplib and libjpeg. The static
# archive's consumers must link them, or any binary that happens to pull those
# objects (e.g. through a shared template instantiation) fails to link.
# Stopgap until the top-level CMakeLists.txt links them into `travexplorer`
# itself (plain names, so the exported target needs no find_dependency).
target_link_libraries(travexplorer PRIVATE cpp-httplib jpeg)

# Extra links for the semantics tests: none. The library itself links
# cpp-httplib and libjpeg (top-level CMakeLists.txt).

# libFuzzer targets, one per parser of outside data (fuzz_<name>.cpp, seed
# corpus in corpus/<name>/). Configured only with clang (libFuzzer is part of
# clang's runtime; Debian: clang-14, libclang-rt-14-dev, libfuzzer-14-dev).
# With the "fuzz" preset (TRAVEXPLORER_FUZZ=ON: the whole tree compiled with
# -fsanitize=fuzzer-no-link,address,undefined) every target also gets a ctest
# entry fuzz_<name> (label "fuzz") that runs it for 10 s; scripts/fuzz runs
# them for longer. Without the preset the binaries still build (replaying
# files works) but the library carries no coverage instrumentation.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  return()
endif()

set(TRAVEXPLORER_FUZZ_SECONDS 10 CACHE STRING "Seconds each fuzz_<name> ctest entry runs")

set(fuzz_core tsplib explorer_config point_cloud octomap model_server)
set(fuzz_sim episodes semantic_table scene)

function(travexplorer_add_fuzzer name)
  set(target fuzz_${name})
  add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${target} PRIVATE travexplorer::travexplorer ${ARGN})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  if(TRAVEXPLORER_FUZZ)
    # New inputs go to the build tree; the checked-in seeds are read only.
    set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
    set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name})
    file(MAKE_DIRECTORY ${work} ${artifacts})
    add_test(NAME ${target}
      COMMAND ${target} -max_total_time=${TRAVEXPLORER_FUZZ_SECONDS} -timeout=20 -rss_limit_mb=2048
              -print_final_stats=1 -artifact_prefix=${artifacts}/
              ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    # fuzz_scene runs without leak detection: Debian's assimp 5.2 leaks on
    # some malformed files (inside libassimp, see docs/reliability.md).
    set(leaks 1)
    if(name STREQUAL "scene")
      set(leaks 0)
    endif()
    set_tests_properties(${target} PROPERTIES LABELS fuzz TIMEOUT 120
      ENVIRONMENT "ASAN_OPTIONS=detect_leaks=${leaks};UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  endif()
endfunction()

foreach(name ${fuzz_core})
  if(name STREQUAL "model_server")
    travexplorer_add_fuzzer(${name} cpp-httplib)
  else()
    travexplorer_add_fuzzer(${name})
  endif()
endforeach()

if(TARGET travexplorer_sim)
  find_package(ZLIB REQUIRED)
  foreach(name ${fuzz_sim})
    travexplorer_add_fuzzer(${name} travexplorer::sim ZLIB::ZLIB)
  endforeach()
endif()

# The library alone builds: configures and builds SOURCE_DIR with tests,
# benchmarks, apps and the simulator off into WORK_DIR/build-lib (the
# strictest configuration: travexplorer::travexplorer and nothing else), then
# checks that apps without the simulator configure and say which apps they
# skip (WORK_DIR/build-apps-nosim, configure only). cmake -P script.
# Inputs: SOURCE_DIR, WORK_DIR, C_COMPILER, CXX_COMPILER, BUILD_TYPE, JOBS,
# and from the calling build, each possibly empty: LAUNCHER (the compiler
# launcher) and PYTHON (the PYTHON_EXECUTABLE ROS 1's catkin needs, see
# scripts/build).
set(common -DCMAKE_C_COMPILER=${C_COMPILER} -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
           -DCMAKE_BUILD_TYPE=${BUILD_TYPE} -DTRAVEXPLORER_BUILD_TESTS=OFF -DTRAVEXPLORER_BUILD_BENCHMARKS=OFF)
if(LAUNCHER)
  list(APPEND common -DCMAKE_C_COMPILER_LAUNCHER=${LAUNCHER} -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
endif()
if(PYTHON)
  list(APPEND common -DPYTHON_EXECUTABLE=${PYTHON})
endif()

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc})\n${out}\n${err}")
  endif()
  set(OUT "${out}" PARENT_SCOPE)
endfunction()

set(lib ${WORK_DIR}/build-lib)
run("configuring the library alone"
    ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${lib} ${common} -DTRAVEXPLORER_BUILD_APPS=OFF -DTRAVEXPLORER_BUILD_SIM=OFF)
run("building the library alone" ${CMAKE_COMMAND} --build ${lib} --parallel ${JOBS})
file(GLOB built ${lib}/libtravexplorer.*)
if(NOT built)
  message(FATAL_ERROR "no libtravexplorer in ${lib}")
endif()
if(EXISTS ${lib}/src/sim OR EXISTS ${lib}/apps OR EXISTS ${lib}/tests)
  message(FATAL_ERROR "the library-only configuration configured more than the library")
endif()

set(apps ${WORK_DIR}/build-apps-nosim)
run("configuring the apps without the simulator"
    ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${apps} ${common} -DTRAVEXPLORER_BUILD_APPS=ON -DTRAVEXPLORER_BUILD_SIM=OFF)
if(NOT OUT MATCHES "demo, sim, simdata, soak and go2-simbridge skipped")
  message(FATAL_ERROR "apps without the simulator: no message naming the skipped apps\n${OUT}")
endif()
message(STATUS "library alone: built ${built}; apps without the simulator: configured, sim apps skipped")

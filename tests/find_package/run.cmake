# Installs the already-built library into WORK_DIR/prefix, then builds the
# consumer project with find_package(travexplorer) and runs it.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install failed (${rc})")
endif()
# Nothing may be installed outside the prefix (catkin used to write its
# workspace files into the configure-time prefix, /usr/local).
file(STRINGS ${BUILD_DIR}/install_manifest.txt installed)
foreach(f ${installed})
  string(FIND "${f}" "${WORK_DIR}/prefix/" at)
  if(NOT at EQUAL 0)
    message(FATAL_ERROR "installed outside the prefix ${WORK_DIR}/prefix: ${f}")
  endif()
endforeach()
list(LENGTH installed n_installed)
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/find_package/consumer
                  -B ${WORK_DIR}/build -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the consumer failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the consumer failed (${rc})")
endif()
execute_process(COMMAND ${WORK_DIR}/build/consumer RESULT_VARIABLE rc OUTPUT_VARIABLE out)
if(NOT rc EQUAL 0 OR NOT out MATCHES "consumer ok")
  message(FATAL_ERROR "consumer run failed (${rc}): ${out}")
endif()
message(STATUS "find_package consumer: ${out} (${n_installed} files installed, all under the prefix)")

# CLI test of travexplorer-atsp: a TSPLIB file solves with exit 0, malformed
# or missing files exit 2 with one message naming the file and line.
if(TARGET travexplorer-atsp)
  add_test(NAME atsp_cli
    COMMAND ${CMAKE_COMMAND}
      -DEXE=$<TARGET_FILE:travexplorer-atsp>
      -DDATA_DIR=${PROJECT_SOURCE_DIR}/../shared/data/tsplib
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/atsp_cli_work
      -P ${CMAKE_CURRENT_SOURCE_DIR}/atsp_cli_test.cmake)
endif()

# CLI test of travexplorer-atsp: a TSPLIB file solves with exit 0, malformed
# or missing files exit 2 with one message naming the file and line.
if(TARGET travexplorer-atsp)
  add_test(NAME atsp_cli
    COMMAND ${CMAKE_COMMAND}
      -DEXE=$<TARGET_FILE:travexplorer-atsp>
      -DDATA_DIR=${PROJECT_SOURCE_DIR}/tests/data/tsplib
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/atsp_cli_work
      -P ${CMAKE_CURRENT_SOURCE_DIR}/atsp_cli_test.cmake)
endif()
# CLI test of travexplorer-plan: .ply/.pcd/.bt maps written by test_map_loader
# plan with exit 0, no path exits 1, bad files and points exit 2.
if(TARGET travexplorer-plan AND TARGET test_map_loader)
  add_test(NAME plan_cli COMMAND test_map_loader --gtest_filter=PlanCli.*)
  set_tests_properties(plan_cli PROPERTIES ENVIRONMENT "TRAVEXPLORER_PLAN_EXE=$<TARGET_FILE:travexplorer-plan>")
endif()

# The Slurm scale-out test (scripts/test-slurm): a single-node Slurm cluster
# on localhost runs the benchmark as a job array plus a merge job, and the
# merged summary must equal a local single-process run. Opt-in: it starts
# munged, slurmctld and slurmd and takes a few minutes.
#   cmake -DTRAVEXPLORER_TEST_SLURM=ON ... && ctest -L slurm --output-on-failure
option(TRAVEXPLORER_TEST_SLURM "Add the Slurm job-array test (starts a local Slurm cluster)" OFF)
if(TRAVEXPLORER_TEST_SLURM AND TARGET travexplorer-sim)
  add_test(NAME slurm_array_merge_matches_local
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/test-slurm
      --sim $<TARGET_FILE:travexplorer-sim> --work ${CMAKE_CURRENT_BINARY_DIR}/slurm_work)
  set_tests_properties(slurm_array_merge_matches_local PROPERTIES
    LABELS slurm TIMEOUT 3600 RUN_SERIAL TRUE
    PASS_REGULAR_EXPRESSION "PASS: merged summary"
    FAIL_REGULAR_EXPRESSION "FAIL:")
endif()

# The Slurm executor against a real single-node Slurm that cluster.sh starts
# for the test (munge, slurmctld, slurmd as root; Debian's slurm-wlm, which
# deploy/test.sh installs). Skipped (exit 77, reason printed) where Slurm
# cannot start: not root, packages missing.
add_executable(test_slurm test_slurm.c)
target_link_libraries(test_slurm PRIVATE tumbler_it_harness)
add_dependencies(test_slurm tumbler)
add_test(NAME slurm_executor
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster.sh $<TARGET_FILE:test_slurm> ${TUMBLER_BIN})
set_tests_properties(slurm_executor PROPERTIES
  LABELS slurm TIMEOUT 180 SKIP_RETURN_CODE 77 RESOURCE_LOCK tumbler_long_jobs
  # Long jobs of ~2 s (th_scene_long): long enough to cancel, requeue and kill.
  ENVIRONMENT "TUMBLER_TEST_LONG_REVS=1500")

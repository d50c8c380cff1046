# Submission throughput and per-job overhead of the Slurm executor against
# the local pool, in one invocation (tests/bench/README.md, "Slurm
# executor"). Built with -DTUMBLER_BENCH=ON, not run by ctest:
#   bash tests/bench/slurm/run.sh [N] [SWEEP] [M] [PACK]
add_executable(bench_slurm bench_slurm.c)
target_link_libraries(bench_slurm PRIVATE tumbler_it_harness)
add_dependencies(bench_slurm tumbler)

# Benchmarks of the studies (built, not run by ctest; tests/bench/README.md
# "Studies" has the commands and the measured numbers).
add_executable(bench_optimum ${CMAKE_CURRENT_SOURCE_DIR}/bench_optimum.c)
target_link_libraries(bench_optimum PRIVATE tumbler_lib)

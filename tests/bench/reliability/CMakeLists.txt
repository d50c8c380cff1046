# Cost of running every job in a worker process of its own (--isolation
# process) against running it on the worker thread (--isolation thread), and
# the chaos run with 50 kills (run.sh). Built, not run by ctest; figures in
# tests/bench/README.md.
add_executable(bench_isolation ${CMAKE_CURRENT_SOURCE_DIR}/bench_isolation.c)
target_link_libraries(bench_isolation PRIVATE tumbler_it_harness)
target_include_directories(bench_isolation PRIVATE ${CMAKE_SOURCE_DIR}/tests/integration)

# Benchmarks of the hybrid engine (built, not run by ctest; see
# tests/bench/README.md, section "hybrid"). The plotter reuses the bench
# raster plotter of tests/bench/geometric.
add_executable(bench_hybrid_plot ${CMAKE_CURRENT_SOURCE_DIR}/bench_hybrid_plot.c
                                 ${CMAKE_SOURCE_DIR}/tests/bench/geometric/plot.c)
target_link_libraries(bench_hybrid_plot PRIVATE tumbler_lib)
target_include_directories(bench_hybrid_plot PRIVATE ${CMAKE_SOURCE_DIR}/tests/bench/geometric)

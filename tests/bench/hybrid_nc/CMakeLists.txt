# The hybrid in non-convex containers (issues #9, #10; built, not run by
# ctest): run.sh drives the runs, this plots their core series
# (tests/bench/README.md, "hybrid in non-convex containers").
add_executable(bench_hybrid_nc_plot ${CMAKE_CURRENT_SOURCE_DIR}/bench_hybrid_nc_plot.c
                                    ${CMAKE_SOURCE_DIR}/tests/bench/geometric/plot.c)
target_link_libraries(bench_hybrid_nc_plot PRIVATE tumbler_lib)
target_include_directories(bench_hybrid_nc_plot PRIVATE ${CMAKE_SOURCE_DIR}/tests/bench/geometric)

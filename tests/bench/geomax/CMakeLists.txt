# Replicate-statistics study of the Table 1 efficiency curves (the pentagon's
# third maximum); built with -DTUMBLER_BENCH=ON, not run by ctest. Commands and
# numbers: tests/bench/README.md.
add_executable(bench_geomax ${CMAKE_CURRENT_SOURCE_DIR}/bench_geomax.c)
target_link_libraries(bench_geomax PRIVATE tumbler_lib)

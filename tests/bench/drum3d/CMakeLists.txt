# drum3d benchmarks: a plain executable, built but not registered with ctest.
# Run: build/tests/bench/drum3d/bench_drum3d error|perf|wobble (see ../README.md).
add_executable(bench_drum3d bench_drum3d.c)
target_include_directories(bench_drum3d PRIVATE ${CMAKE_SOURCE_DIR}/engine)
target_link_libraries(bench_drum3d PRIVATE tumbler_lib)

# Benchmarks of the geometric engine (built, not run by ctest; see
# tests/bench/README.md for the commands and the measured numbers).
add_executable(bench_geo_speed ${CMAKE_CURRENT_SOURCE_DIR}/bench_geo_speed.c)
target_link_libraries(bench_geo_speed PRIVATE tumbler_lib)
add_executable(bench_geo_table1 ${CMAKE_CURRENT_SOURCE_DIR}/bench_geo_table1.c
                                ${CMAKE_CURRENT_SOURCE_DIR}/plot.c)
target_link_libraries(bench_geo_table1 PRIVATE tumbler_lib)
add_executable(bench_geo_resolution ${CMAKE_CURRENT_SOURCE_DIR}/bench_geo_resolution.c)
target_link_libraries(bench_geo_resolution PRIVATE tumbler_lib)
# The random map's statistical check drives the engine's private header.
add_executable(bench_geo_randmap ${CMAKE_CURRENT_SOURCE_DIR}/bench_geo_randmap.c)
target_link_libraries(bench_geo_randmap PRIVATE tumbler_lib)
target_include_directories(bench_geo_randmap PRIVATE ${CMAKE_SOURCE_DIR}/engine)
add_executable(bench_geo_nonconvex ${CMAKE_CURRENT_SOURCE_DIR}/bench_geo_nonconvex.c
                                   ${CMAKE_CURRENT_SOURCE_DIR}/plot.c)
target_link_libraries(bench_geo_nonconvex PRIVATE tumbler_lib)

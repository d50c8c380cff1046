# dem benchmarks (built, not run by ctest): dem_run runs a scene file through
# tm_scene_check + tm_run; dem_dt_study tabulates error against time step and
# wall time. The peer comparison is run.sh in this folder.
add_executable(dem_run ${CMAKE_CURRENT_SOURCE_DIR}/dem_run.c)
target_link_libraries(dem_run PRIVATE tumbler_lib)
add_executable(dem_dt_study ${CMAKE_CURRENT_SOURCE_DIR}/dem_dt_study.c)
target_link_libraries(dem_dt_study PRIVATE tumbler_lib)

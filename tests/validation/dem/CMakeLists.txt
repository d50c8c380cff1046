# Validation of the dem engine (MODEL.md section 3). Each test is a C program
# linked with tumbler_lib that calls the dem kernels (include/tumbler/dem.h) or
# tm_scene_check + tm_run; references are GSL rk8pd integrations and closed
# forms. Budget: about 3 minutes for the whole folder on a loaded 2-core machine.
set(dem_validation_tests impact energy friction extreme segregation engine threads lacey subset walls law fill ckpt layout geo_lacey)
foreach(t ${dem_validation_tests})
  add_executable(dem_${t} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
  target_link_libraries(dem_${t} PRIVATE tumbler_lib)
  target_include_directories(dem_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME dem_${t} COMMAND dem_${t})
  set_tests_properties(dem_${t} PROPERTIES LABELS validation TIMEOUT 240
                       ENVIRONMENT "OMP_NUM_THREADS=1")
endforeach()
target_compile_definitions(dem_engine PRIVATE TUMBLER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_compile_definitions(dem_lacey PRIVATE TUMBLER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_compile_definitions(dem_law PRIVATE TUMBLER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

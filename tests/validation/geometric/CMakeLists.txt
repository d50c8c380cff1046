# Validation of the geometric engine (issue 3): geometry against closed forms,
# the wedge-exchange kernel (mass, interface, rank invariant), determinism at 1
# and 2 threads, bad and extreme input, the paper's Table 1 and the CLI.
# Budget: ~1 minute together on this machine (Table 1 is the largest).
set(geo_tests geometry kernel determinism inputs table1 singular nonconvex)
foreach(t ${geo_tests})
  add_executable(validation_geo_${t} ${CMAKE_CURRENT_SOURCE_DIR}/test_geo_${t}.c)
  target_link_libraries(validation_geo_${t} PRIVATE tumbler_lib)
  # The kernel test drives engine/geometric/grid.c directly (private header).
  target_include_directories(validation_geo_${t} PRIVATE ${CMAKE_SOURCE_DIR}/engine)
  add_test(NAME validation_geo_${t} COMMAND validation_geo_${t})
  set_tests_properties(validation_geo_${t} PROPERTIES LABELS validation TIMEOUT 180)
endforeach()
add_executable(validation_geo_cli ${CMAKE_CURRENT_SOURCE_DIR}/test_geo_cli.c)
target_link_libraries(validation_geo_cli PRIVATE tumbler_lib)
add_test(NAME validation_geo_cli
         COMMAND validation_geo_cli ${TUMBLER_BIN} ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(validation_geo_cli PROPERTIES LABELS validation TIMEOUT 120)
# Table 1 writes geometric-table1.csv beside its binary.
target_compile_definitions(validation_geo_table1 PRIVATE
                           GEO_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
# Table 1 at fill steps of 0.01 with 16 seeds a point: the suite's largest test.
set_tests_properties(validation_geo_table1 PROPERTIES TIMEOUT 900)

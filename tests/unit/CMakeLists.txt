# Unit tests of libtumbler's shared modules (json, error, geometry, image,
# result, run) and of the schema validator. LABEL unit; each runs in well under
# a second, the TIMEOUT only guards against a hang.
set(tumbler_unit_tests json error geometry image result_run schema)
foreach(t ${tumbler_unit_tests})
  add_executable(unit_${t} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
  target_link_libraries(unit_${t} PRIVATE tumbler_lib)
  add_test(NAME unit_${t} COMMAND unit_${t})
  set_tests_properties(unit_${t} PROPERTIES LABELS unit TIMEOUT 60)
endforeach()
# The schema test reads schema/examples/ from the source tree.
target_compile_definitions(unit_schema PRIVATE TUMBLER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

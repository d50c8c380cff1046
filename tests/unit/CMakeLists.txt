# Unit tests of libtumbler's shared modules (json, error, geometry, image,
# result, run) and of the schema validator. LABEL unit; each runs in well under
# a second, the TIMEOUT only guards against a hang.
set(tumbler_unit_tests json error geometry image picture result_run run_contract schema)
foreach(t ${tumbler_unit_tests})
  add_executable(unit_${t} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
  target_link_libraries(unit_${t} PRIVATE tumbler_lib)
  add_test(NAME unit_${t} COMMAND unit_${t})
  set_tests_properties(unit_${t} PROPERTIES LABELS unit TIMEOUT 60)
endforeach()
# The schema test reads schema/examples/ from the source tree.
target_compile_definitions(unit_schema PRIVATE TUMBLER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# ...and lints the schemas through a private header of libtumbler.
target_include_directories(unit_schema PRIVATE ${CMAKE_SOURCE_DIR}/engine)

# Differential test of the validator against python-jsonschema (an
# independent 2020-12 implementation) over mutated example scenes; registered
# only where python3 has jsonschema (Debian: python3-jsonschema).
add_executable(schema_lines ${CMAKE_CURRENT_SOURCE_DIR}/schema_lines.c)
target_link_libraries(schema_lines PRIVATE tumbler_lib)
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import jsonschema"
                  RESULT_VARIABLE tumbler_have_jsonschema OUTPUT_QUIET ERROR_QUIET)
  if(tumbler_have_jsonschema EQUAL 0)
    add_test(NAME unit_schema_differential
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/schema_differential.py
                     $<TARGET_FILE:schema_lines> ${CMAKE_SOURCE_DIR}/schema --count 2000)
    add_test(NAME unit_result_schema_differential
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/schema_differential.py
                     $<TARGET_FILE:schema_lines> ${CMAKE_SOURCE_DIR}/schema --count 300
                     --ref result.schema.json)
    set_tests_properties(unit_schema_differential unit_result_schema_differential PROPERTIES
                         LABELS unit TIMEOUT 60 SKIP_RETURN_CODE 77)
  endif()
endif()

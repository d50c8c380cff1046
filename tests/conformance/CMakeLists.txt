# The conformance suite over every registered engine (test_conformance.c).
# libtumbler's allocations are counted and made to fail by wrapping malloc,
# calloc, realloc and free at link time (alloc.c); the library is static, so
# every call from its objects is wrapped. One test per engine (so ctest -j
# spreads them), and one per deliberate defect of a broken engine, which
# passes only when the suite catches that defect.
add_executable(conformance test_conformance.c alloc.c)
target_link_libraries(conformance PRIVATE tumbler_lib)
target_include_directories(conformance PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(conformance PRIVATE TUMBLER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_options(conformance PRIVATE
  -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc -Wl,--wrap=free)
# A new engine gets its test by registering: the names come from the registry
# source at configure time (re-run cmake after adding one).
file(STRINGS ${CMAKE_SOURCE_DIR}/engine/registry.c conf_lines REGEX "^ *&tm_engine_[a-z0-9_]+,")
set(conf_engines)
foreach(line ${conf_lines})
  string(REGEX REPLACE "^ *&tm_engine_([a-z0-9_]+),.*" "\\1" eng "${line}")
  list(APPEND conf_engines ${eng})
  add_test(NAME conformance_${eng} COMMAND conformance ${eng})
  set_tests_properties(conformance_${eng} PROPERTIES LABELS conformance TIMEOUT 600)
endforeach()
add_test(NAME conformance_covered COMMAND conformance --covered ${conf_engines})
set_tests_properties(conformance_covered PROPERTIES LABELS conformance TIMEOUT 30)
foreach(mode determinism threads progress outputs cancel alloc)
  add_test(NAME conformance_catches_${mode} COMMAND conformance --broken ${mode})
  set_tests_properties(conformance_catches_${mode} PROPERTIES LABELS conformance TIMEOUT 600)
endforeach()

# The parameter tables (engine/param.h) against schema/engines/*.json.
add_executable(conformance_params test_params.c)
target_link_libraries(conformance_params PRIVATE tumbler_lib)
target_include_directories(conformance_params PRIVATE ${CMAKE_SOURCE_DIR}/tests
                           ${CMAKE_SOURCE_DIR}/engine)
add_test(NAME conformance_params COMMAND conformance_params)
set_tests_properties(conformance_params PROPERTIES LABELS conformance TIMEOUT 30)

# Validation of the hybrid engine (MODEL.md section 4): the geometry against
# constructions with known answers (synthetic beds below a known surface,
# polygon areas against Monte Carlo counts), and the engine through
# tm_scene_check + tm_run on a few hundred particles (seconds).
set(hybrid_validation_tests geometry engine guard nonconvex)
foreach(t ${hybrid_validation_tests})
  add_executable(hybrid_${t} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
  target_link_libraries(hybrid_${t} PRIVATE tumbler_lib)
  target_compile_definitions(hybrid_${t} PRIVATE TUMBLER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME hybrid_${t} COMMAND hybrid_${t})
  set_tests_properties(hybrid_${t} PROPERTIES LABELS validation TIMEOUT 240
                       ENVIRONMENT "OMP_NUM_THREADS=1")
endforeach()

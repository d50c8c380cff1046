# drum3d validation: reference numbers, the paper's Figure 7 centroid test,
# D against the axial step, conservation/determinism/scene errors, and a cheap
# wobbling check; the V-blender's two piles and wobbling (test_d3_vee). C programs linked with tumbler_lib that call tm_scene_check
# and tm_run directly (the CLI's path). Budget: ~2.5 minutes together.
foreach(t models centroid conservation wobble vee)
  add_executable(test_d3_${t} test_d3_${t}.c)
  target_include_directories(test_d3_${t} PRIVATE ${CMAKE_SOURCE_DIR}/engine
                             ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(test_d3_${t} PRIVATE tumbler_lib)
  target_compile_definitions(test_d3_${t} PRIVATE
                             D3_EXAMPLES_DIR="${CMAKE_SOURCE_DIR}/schema/examples")
  add_test(NAME drum3d_${t} COMMAND test_d3_${t})
  set_tests_properties(drum3d_${t} PROPERTIES LABELS validation TIMEOUT 240)
endforeach()

# Validation of the studies (issue 13): the optimum study against a closed
# form and against the dense sweep on two Table 1 shapes; the iterative
# interface gives the same answer whatever order results come back in.
# Budget: ~30 s on this machine.
add_executable(validation_studies_optimum ${CMAKE_CURRENT_SOURCE_DIR}/test_optimum.c)
target_link_libraries(validation_studies_optimum PRIVATE tumbler_lib)
target_include_directories(validation_studies_optimum PRIVATE ${CMAKE_SOURCE_DIR}/tests/bench/studies)
add_test(NAME validation_studies_optimum COMMAND validation_studies_optimum)
set_tests_properties(validation_studies_optimum PROPERTIES LABELS validation TIMEOUT 300)

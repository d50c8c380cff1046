# Validation of the studies (issue 13): the optimum study against a closed
# form and against the dense sweep on two Table 1 shapes; the iterative
# interface gives the same answer whatever order results come back in.
# Budget: ~30 s on this machine.
add_executable(validation_studies_optimum ${CMAKE_CURRENT_SOURCE_DIR}/test_optimum.c)
target_link_libraries(validation_studies_optimum PRIVATE tumbler_lib)
target_include_directories(validation_studies_optimum PRIVATE ${CMAKE_SOURCE_DIR}/tests/bench/studies)
add_test(NAME validation_studies_optimum COMMAND validation_studies_optimum)
set_tests_properties(validation_studies_optimum PROPERTIES LABELS validation TIMEOUT 300)

# The shared dem/hybrid bed observer's core and interface_angle on a
# hand-built lattice (tumbler/dem_observe.h); milliseconds.
add_executable(validation_studies_observe ${CMAKE_CURRENT_SOURCE_DIR}/test_observe.c)
target_link_libraries(validation_studies_observe PRIVATE tumbler_lib)
add_test(NAME validation_studies_observe COMMAND validation_studies_observe)
set_tests_properties(validation_studies_observe PROPERTIES LABELS validation TIMEOUT 60)

# The precession study's fit against the closed form of a least-squares
# line on synthetic angles (a test engine); milliseconds.
add_executable(validation_studies_precession ${CMAKE_CURRENT_SOURCE_DIR}/test_precession.c)
target_link_libraries(validation_studies_precession PRIVATE tumbler_lib)
add_test(NAME validation_studies_precession COMMAND validation_studies_precession)
set_tests_properties(validation_studies_precession PROPERTIES LABELS validation TIMEOUT 60)

# The largest gap between cancellation checks of an engine on a scene
# (tests/bench/README.md, "Cancellation gap"). Built, not run by ctest.
add_executable(bench_cancel_gap bench_cancel_gap.c)
target_link_libraries(bench_cancel_gap PRIVATE tumbler_lib)

# libFuzzer targets (cmake -DTUMBLER_FUZZ=ON -DCMAKE_C_COMPILER=clang; needs the
# Debian packages clang and libomp-dev). Not part of ctest: run them by hand,
# see tests/fuzz/README.md.
add_executable(fuzz_scene ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_scene.c)
target_link_libraries(fuzz_scene PRIVATE tumbler_lib)
target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)

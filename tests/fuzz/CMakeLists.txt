# libFuzzer targets (cmake -DTUMBLER_FUZZ=ON -DCMAKE_C_COMPILER=clang; needs the
# Debian packages clang and libomp-dev). Not part of ctest: run them by hand,
# see tests/fuzz/README.md.
add_executable(fuzz_scene ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_scene.c)
target_link_libraries(fuzz_scene PRIVATE tumbler_lib)
target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)

# The daemon's request handling in process (server/ without main.c), fed raw
# request bytes over loopback; see tests/fuzz/README.md.
file(GLOB tumbler_fuzz_server_sources ${CMAKE_SOURCE_DIR}/server/*.c)
list(FILTER tumbler_fuzz_server_sources EXCLUDE REGEX "/main\\.c$")
add_executable(fuzz_http ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_http.c ${tumbler_fuzz_server_sources}
                         ${TUMBLER_MIGRATIONS})
target_include_directories(fuzz_http PRIVATE ${CMAKE_SOURCE_DIR}/server)
target_link_libraries(fuzz_http PRIVATE tumbler_lib PkgConfig::MHD PkgConfig::SQLITE)
target_link_options(fuzz_http PRIVATE -fsanitize=fuzzer)

# The HTTP fuzz target (tests/fuzz/fuzz_http.c) as a bounded ctest: a build
# of its own (build/fuzz-ci: clang, libFuzzer, ASan + UBSan, the whole
# library instrumented), made by the target fuzz_http_build (deploy/test.sh
# builds it before ctest; the test rebuilds it incrementally), then 20 s of
# fuzzing from the committed seeds in tests/fuzz/http-corpus. A crash, a
# sanitizer report, a hang or a malformed answer fails the test. Skipped
# (with the reason) only when clang cannot build a libFuzzer program.
if(TUMBLER_FUZZ)
  return() # the fuzz build itself
endif()
find_program(TUMBLER_CLANG NAMES clang clang-14)
if(TUMBLER_CLANG)
  include(ExternalProject)
  ExternalProject_Add(fuzz_http_build
    SOURCE_DIR ${CMAKE_SOURCE_DIR}
    BINARY_DIR ${CMAKE_BINARY_DIR}/fuzz-ci
    CMAKE_ARGS -DCMAKE_C_COMPILER=${TUMBLER_CLANG} -DTUMBLER_FUZZ=ON -DTUMBLER_TESTS=ON
               -DTUMBLER_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
    BUILD_COMMAND ${CMAKE_COMMAND} --build <BINARY_DIR> --target fuzz_http -j2
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    EXCLUDE_FROM_ALL ON)
endif()
add_test(NAME fuzz_http_bounded
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz_http.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR} "${TUMBLER_CLANG}")
set_tests_properties(fuzz_http_bounded PROPERTIES LABELS fuzz SKIP_RETURN_CODE 77 TIMEOUT 900)

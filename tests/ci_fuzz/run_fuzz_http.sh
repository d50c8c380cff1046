#!/usr/bin/env bash
# run_fuzz_http.sh BUILD SOURCE CLANG: builds fuzz_http (build/fuzz-ci, the
# target fuzz_http_build) and fuzzes the daemon's request handling for 20 s
# from the seeds in tests/fuzz/http-corpus. Exit 0: no finding; 77: skipped
# (no usable clang, the reason printed); else the fuzzer's failure.
set -uo pipefail
build=$1 src=$2 clang=${3:-}
if [ -z "$clang" ] || ! command -v "$clang" >/dev/null 2>&1; then
  echo "SKIP: no clang (deploy/lib.sh TUMBLER_FUZZ_PACKAGES installs it)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }\n' >"$tmp/probe.c"
if ! "$clang" -fsanitize=fuzzer "$tmp/probe.c" -o "$tmp/probe" 2>"$tmp/probe.log"; then
  echo "SKIP: $clang cannot link -fsanitize=fuzzer (the libFuzzer runtime, libclang-rt-14-dev):"
  cat "$tmp/probe.log"
  exit 77
fi
# incremental (deploy/test.sh built it before ctest)
if ! cmake --build "$build" --target fuzz_http_build >"$tmp/build.log" 2>&1; then
  tail -40 "$tmp/build.log"
  echo "FAIL: the fuzz build failed"
  exit 1
fi
bin=$build/fuzz-ci/tests/fuzz/fuzz_http
mkdir -p "$tmp/corpus"
cp "$src"/tests/fuzz/http-corpus/* "$tmp/corpus/"
cd "$tmp"
"$bin" "$tmp/corpus" -max_len=2048 -timeout=10 -rss_limit_mb=4096 -max_total_time=20 \
  -print_final_stats=1 2>&1 | tail -25
rc=${PIPESTATUS[0]}
echo "fuzz_http: exit $rc after 20 s"
exit "$rc"

#!/usr/bin/env bash
# Quick start 2: install what is missing (Debian 12), build ./build (-O2)
# and run the whole test suite through ctest: unit, validation, integration
# (the real daemon on loopback ports), schema (validators from the npm
# registry). Exits with ctest's status. Extra arguments go to ctest
# (e.g. -L integration).
set -euo pipefail
cd "$(dirname "$0")/.."
. deploy/lib.sh

need_packages "${TUMBLER_BUILD_PACKAGES[@]}"
# tests/slurm: slurmctld, slurmd and munged, started by the test (as root)
need_packages "${TUMBLER_SLURM_PACKAGES[@]}"
need_commands node:nodejs npm:npm wrk:wrk
# tests/browser: Debian's chromium, driven headless by playwright-core
need_commands chromium:chromium
mkdir -p build
# tests/ci_fuzz: the fuzz target's own clang build, made here so that ctest's
# time goes to fuzzing (the test skips, saying why, without clang)
need_packages "${TUMBLER_FUZZ_PACKAGES[@]}" ||
  echo "deploy: clang/libFuzzer not installed; fuzz_http_bounded will skip" >&2
build_tumbler
if command -v clang >/dev/null 2>&1; then
  cmake --build build --target fuzz_http_build >build/fuzz-ci.log 2>&1 ||
    echo "deploy: the fuzz build failed (build/fuzz-ci.log); fuzz_http_bounded will fail" >&2
fi

# -j2: two tests at a time on this 2-core machine. The timing-sensitive tests
# (cancel within 1 s, crash recovery, full queue) share a RESOURCE_LOCK so two
# CPU-heavy daemons never overlap, and their time limits have head room for a
# loaded machine; everything else is independent (own temp dir, own port).
log=build/ctest.log
set +e
ctest --test-dir build --output-on-failure -j2 "$@" 2>&1 | tee "$log"
status=${PIPESTATUS[0]}
set -e
echo
grep -E '^[0-9]+% tests passed' "$log" || echo "ctest printed no summary (status $status)"
exit "$status"

#!/usr/bin/env bash
# Starts the private single-node Slurm of tests/slurm/cluster.sh and runs
# bench_slurm against it: bash tests/bench/slurm/run.sh [N] [SWEEP] [M] [PACK]
set -euo pipefail
cd "$(dirname "$0")/../../.."
[ -x build/tests/bench/slurm/bench_slurm ] || {
  cmake -S . -B build -DTUMBLER_BENCH=ON >/dev/null && cmake --build build -j2 --target bench_slurm tumbler >/dev/null; }
uptime
exec nice -n 10 bash tests/slurm/cluster.sh build/tests/bench/slurm/bench_slurm build/tumbler "$@"

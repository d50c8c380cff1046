#!/usr/bin/env bash
# The chaos test of ctest (tests/integration/test_chaos.c) with more kills:
#   bash tests/bench/reliability/chaos.sh [KILLS=50] [SEED]
# Builds nothing: run after `bash deploy/test.sh` (or cmake --build build).
set -euo pipefail
cd "$(dirname "$0")/../../.."
kills=${1:-50}
seed=${2:-$(date +%s)}
uptime
TUMBLER_CHAOS_KILLS=$kills TUMBLER_CHAOS_SEED=$seed \
  build/tests/integration/it_chaos build/tumbler | grep -E 'chaos|FAIL|passed'

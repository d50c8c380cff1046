#!/usr/bin/env bash
# Static checks of deploy/: every script parses (bash -n), the systemd unit
# passes `systemd-analyze verify` (with ExecStart pointed at the built binary)
# and its offline security exposure stays at or below 2.0 ("OK"), and the
# Slurm script runs a scene end to end with a stand-in `sbatch` environment.
# Usage: deploy_check.sh SOURCE_DIR TUMBLER_BIN
set -uo pipefail
src=$1
bin=$2
fail=0
pass=0
check() { # check DESCRIPTION COMMAND...
  local what=$1; shift
  if "$@" >/tmp/deploy-check.$$ 2>&1; then
    pass=$((pass + 1))
  else
    fail=$((fail + 1))
    echo "FAIL $what"; sed 's/^/     /' /tmp/deploy-check.$$ | head -20
  fi
}
for f in "$src"/deploy/*.sh "$src"/.ci/run "$src"/deploy/slurm/*.sbatch; do
  check "bash -n $f" bash -n "$f"
done
tmp=$(mktemp -d /tmp/tumbler-deploy-XXXXXX)
trap 'rm -rf "$tmp" /tmp/deploy-check.$$' EXIT
if command -v systemd-analyze >/dev/null; then
  sed "s|/usr/local/bin/tumbler|$bin|g" "$src/deploy/tumblerd.service" >"$tmp/tumblerd.service"
  check "systemd-analyze verify tumblerd.service" systemd-analyze verify "$tmp/tumblerd.service"
  exposure() {
    local out level
    out=$(systemd-analyze security --offline=true "$tmp/tumblerd.service" 2>&1) || true
    level=$(echo "$out" | sed -n 's/.*Overall exposure level for tumblerd.service: \([0-9.]*\).*/\1/p')
    echo "exposure ${level:-unknown}"
    [ -n "$level" ] && awk "BEGIN { exit !($level <= 2.0) }"
  }
  check "tumblerd.service security exposure <= 2.0" exposure
else
  echo "note: no systemd-analyze; unit not verified"
fi
# The Slurm batch script is plain bash: run it as Slurm would, with the
# built binary as `tumbler`, on a small scene.
cat >"$tmp/scene.json" <<'EOS'
{"engine":"geometric","label":"slurm","container":{"shape":"circle","radius":0.1},"fill":{"level":0.3},
 "rotation":{"direction":"cw","revolutions":2},"resolution":{"cells":32},"outputs":["interface","efficiency","snapshots"],"seed":1}
EOS
slurm_run() {
  (cd "$tmp" && SLURM_CPUS_PER_TASK=1 TUMBLER="$bin" bash "$src/deploy/slurm/tumbler-run.sbatch" scene.json out.json) &&
    grep -q '"summary"' "$tmp/out.json" && ls "$tmp"/out-artifacts/*.png >/dev/null
}
check "slurm/tumbler-run.sbatch writes the result and artifacts" slurm_run
echo "integration_deploy: $pass passed, $fail failed"
[ "$fail" -eq 0 ]

#!/bin/bash
# The dem precession study of tests/bench/README.md "Studies", through the
# real daemon (children are jobs; one worker, niced, one thread: 2 cores for
# 6 engineers), the production path for a study's children.
#   bash tests/bench/studies/precession.sh [BODY.json] [OUT_DIR] [PORT]
set -e
cd "$(dirname "$0")/../../.."
BODY=${1:-tests/bench/studies/precession-dem.json}
OUT=${2:-build/bench-precession}
PORT=${3:-18931}
mkdir -p "$OUT"
uptime
# a daemon already answering on PORT is used (its jobs go first); else one is started
if ! curl -sf localhost:$PORT/health > /dev/null; then
  build/tumbler serve --listen 127.0.0.1:$PORT --db "$OUT/bench.db" --workers 1 --threads-per-job 1 \
    > "$OUT/serve.log" 2>&1 &
  PID=$!
  trap 'kill $PID 2>/dev/null' EXIT
  for i in $(seq 50); do curl -sf localhost:$PORT/health > /dev/null && break; sleep 0.2; done
fi
ID=$(curl -sf -XPOST localhost:$PORT/jobs -H 'Content-Type: application/json' --data-binary @"$BODY" |
     python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])')
echo "study $ID"
while :; do
  S=$(curl -sf localhost:$PORT/jobs/$ID | python3 -c 'import json, sys; j = json.load(sys.stdin); print(j["status"], j.get("progress"))')
  case "$S" in successful*|failed*|dismissed*) break ;; esac
  sleep 10
done
echo "final: $S"
curl -sf localhost:$PORT/jobs/$ID/results > "$OUT/result.json"
curl -sf localhost:$PORT/jobs/$ID/artifacts/precession.svg > "$OUT/precession.svg"
uptime
cp "$OUT/precession.svg" tests/bench/figures/$(basename "$BODY" .json).svg
python3 - "$OUT/result.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for r in d["study"]["precession"]["runs"]:
    print("%-22s count %5s fill %.3f theta_p %s +- %s deg/rev (%s points) core_bed %.3f" % (
        r["material"], r.get("count"), r["fill"], r.get("theta_p_deg_per_rev"), r.get("stderr"),
        r["points"], r.get("core_bed_fraction", float("nan"))))
print("cost", {k: d["cost"].get(k) for k in ("points_cpu_seconds", "children", "steps")})
PY

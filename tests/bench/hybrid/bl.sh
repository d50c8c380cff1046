#!/usr/bin/env bash
# Boundary-layer convergence of the hybrid (tests/bench/README.md, "hybrid"):
# the Figure 18 mix (3:1, small ones denser) with boundary_layer = 2, 4, 6,
# 8, 12 mean diameters, SEEDS seeds each (the seed changes the packing, so
# the spread over seeds is the noise the convergence is judged against);
# per width the mean and standard deviation over seeds of the final
# segregation and Lacey indices, the mean's change against the widest
# layer, rotation CPU seconds and DEM work.
# Usage: tests/bench/hybrid/bl.sh [REVOLUTIONS] [FILL] [THREADS] [SEEDS]
#   RADIUS (m, default 0.04), RPM (default the example's 1), ANGLES
#   ("dynamic static" degrees, default "31 25": given, so no calibration run
#   is spent per job; empty = calibrate), WIDTHS (default "2 4 6 8 12").
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-0.5}
FILL=${2:-0.4}
THREADS=${3:-1}
SEEDS=${4:-1}
RADIUS=${RADIUS:-0.04}
RPM=${RPM:-1}
ANGLES=${ANGLES-"31 25"}
WIDTHS=${WIDTHS:-"2 4 6 8 12"}
OUT=build/bench-hybrid/bl-R$RADIUS-f$FILL
mkdir -p "$OUT"
echo "load: $(uptime)"
for seed in $(seq 1 "$SEEDS"); do
  for bl in $WIDTHS; do
    python3 - "$bl" "$REVS" "$FILL" "$RADIUS" "$seed" "$RPM" "$ANGLES" <<'PY' > "$OUT/bl$bl-s$seed.json"
import json, sys
s = json.load(open("schema/examples/hybrid-segregation-slab.json"))
s["hybrid"]["boundary_layer"] = float(sys.argv[1])
s["rotation"]["revolutions"] = float(sys.argv[2])
s["fill"]["level"] = float(sys.argv[3])
s["container"]["radius"] = float(sys.argv[4])
s["seed"] = int(sys.argv[5])
s["rotation"]["rpm"] = float(sys.argv[6])
a = sys.argv[7].split()
if a:
    s["material"] = {"dynamic_angle": float(a[0]), "static_angle": float(a[1])}
s["outputs"] = ["segregation", "lacey"]
print(json.dumps(s))
PY
    nice -n 10 ${BIN:-build/tumbler} run "$OUT/bl$bl-s$seed.json" --threads "$THREADS" > "$OUT/bl$bl-s$seed.out"
  done
done
python3 - "$OUT" "$WIDTHS" <<'PY'
import json, sys, glob, statistics as stt
o, widths = sys.argv[1], [int(w) for w in sys.argv[2].split()]
r = {bl: [json.load(open(p)) for p in sorted(glob.glob("%s/bl%d-s*.out" % (o, bl)))] for bl in widths}
sd = lambda v: stt.stdev(v) if len(v) > 1 else float("nan")
mean = {bl: stt.mean(d["summary"]["segregation_final"] for d in r[bl]) for bl in widths}
lmean = {bl: stt.mean(d["summary"]["lacey_final"] for d in r[bl]) for bl in widths}
ref, lref = mean[widths[-1]], lmean[widths[-1]]
print("particles %d, seeds %d" % (r[widths[0]][0]["cost"]["particles"], len(r[widths[0]])))
print("| boundary_layer (d) | segregation_final mean (sd) | error vs %d | lacey_final mean (sd) | error vs %d | dem_fraction | rotation CPU s (mean) | rotation work (mean) |" % (widths[-1], widths[-1]))
print("|---|---|---|---|---|---|---|---|")
for bl in widths:
    ds = r[bl]
    seg = [d["summary"]["segregation_final"] for d in ds]; lac = [d["summary"]["lacey_final"] for d in ds]
    print("| %d | %.4f (%.4f) | %+.4f | %.4f (%.4f) | %+.4f | %.3f | %.1f | %.3g |" % (bl, mean[bl], sd(seg),
          mean[bl] - ref, lmean[bl], sd(lac), lmean[bl] - lref,
          stt.mean(d["summary"]["hybrid"]["dem_fraction_mean"] for d in ds),
          stt.mean(d["cost"].get("rotation_cpu_seconds", float("nan")) for d in ds),
          stt.mean(d["cost"]["rotation_particle_steps"] for d in ds)))
PY
echo "load: $(uptime)"

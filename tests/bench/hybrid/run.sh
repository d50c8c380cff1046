#!/usr/bin/env bash
# Hybrid against full DEM on the same scene, rpm, revolutions and particles,
# in one invocation (tests/bench/README.md, section "hybrid"):
#   1. speed: the dem and hybrid engines on one scene (default: two identical
#      species side by side in a quasi-2-D drum, 1 rpm); prints the wall time
#      of the rotation and of the whole run, the DEM work (particle-steps),
#      and their ratios;
#   2. the mean fraction of particles in DEM per avalanche at f = 0.3, 0.4,
#      0.6, 0.75 (the Figure 18 bidisperse scene, a few avalanches each).
# Usage: tests/bench/hybrid/run.sh [REVOLUTIONS] [THREADS]   (build/ must exist)
# Scene knobs (defaults: the example's shallow bed, R = 3 cm, f = 0.3, 1 rpm):
#   RADIUS (m), FILL (level), RPM, DEM_REVS (full dem's revolutions; default
#   REVOLUTIONS). Full DEM's work is exactly particles x steps, linear in the
#   revolutions (fixed dt, every particle every step), so with DEM_REVS <
#   REVOLUTIONS the ratios are per revolution: dem's cost scaled by
#   REVOLUTIONS/DEM_REVS, both rates measured in this invocation.
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-0.5}
PARTS=${PARTS:-"speed fractions"}
THREADS=${2:-1}
BIN=${BIN:-build/tumbler}
DEM_REVS=${DEM_REVS:-$REVS}
OUT=build/bench-hybrid
mkdir -p "$OUT"
echo "load: $(uptime)"
python3 - "$REVS" "${RADIUS:-}" "${FILL:-}" "${RPM:-}" <<'PY2' > "$OUT/speed-hybrid.json"
import json, sys
s = json.load(open("schema/examples/hybrid-identical-side-by-side.json"))
s["rotation"]["revolutions"] = float(sys.argv[1])
if sys.argv[2]: s["container"]["radius"] = float(sys.argv[2])
if sys.argv[3]: s["fill"]["level"] = float(sys.argv[3])
if sys.argv[4]: s["rotation"]["rpm"] = float(sys.argv[4])
s["outputs"] = ["lacey"]
print(json.dumps(s))
PY2
python3 - "$OUT/speed-hybrid.json" "$DEM_REVS" <<'PY2' > "$OUT/speed-dem.json"
import json, sys
s = json.load(open(sys.argv[1]))
s["engine"] = "dem"
s["rotation"]["revolutions"] = float(sys.argv[2])
for k in ("material", "hybrid", "initial"):
    s.pop(k, None)
print(json.dumps(s))
PY2
if [[ " $PARTS " == *" speed "* ]]; then
nice -n 10 $BIN run "$OUT/speed-dem.json" --threads "$THREADS" > "$OUT/speed-dem.out"
echo "dem done: $(uptime)"
TUMBLER_HYBRID_TRACE=1 nice -n 10 $BIN run "$OUT/speed-hybrid.json" --threads "$THREADS" > "$OUT/speed-hybrid.out" 2> "$OUT/speed-hybrid.trace"
python3 - "$OUT" "$REVS" "$DEM_REVS" <<'PY2'
import json, sys, math
o = sys.argv[1]; rh = float(sys.argv[2]); rd = float(sys.argv[3])
d = json.load(open(o + "/speed-dem.out")); h = json.load(open(o + "/speed-hybrid.out"))
sc = json.load(open(o + "/speed-hybrid.json"))
dc, hc = d["cost"], h["cost"]; y = h["summary"]["hybrid"]
rpm = sc["rotation"]["rpm"]; R = sc["container"]["radius"]
w = 2 * math.pi * rpm / 60
print("speed: %d particles, R = %g m, f = %g, %g rpm (Froude w^2 R/g = %.2g); hybrid %g rev, dem %g rev" %
      (hc["particles"], R, sc["fill"]["level"], rpm, w * w * R / 9.81, rh, rd))
dw = dc["rotation_steps"] * dc["particles"]
print("  dem    particles %d  wall %.1f s  cpu %.1f s  rotation %.1f s  rotation particle-steps %.3g" %
      (dc["particles"], dc["wall_seconds"], dc["cpu_seconds"], dc["rotation_seconds"], dw))
print("  hybrid particles %d  wall %.1f s  cpu %.1f s  rotation %.1f s  rotation particle-steps %.3g  avalanches %d  cut %d  dem_fraction_mean %.3f  shell %.3f" %
      (hc["particles"], hc["wall_seconds"], hc["cpu_seconds"], hc["rotation_seconds"], hc["rotation_particle_steps"],
       y["avalanches"], y["avalanches_cut_at_max_time"], y["dem_fraction_mean"], y["shell_fraction_mean"]))
k = rh / rd
print("  per %g revolution (dem scaled x%.3g): dem rotation wall %.1f s, work %.3g; hybrid rotation wall %.1f s, work %.3g" %
      (rh, k, dc["rotation_seconds"] * k, dw * k, hc["rotation_seconds"], hc["rotation_particle_steps"]))
print("  ratio dem/hybrid: rotation wall %.1fx, rotation work %.1fx (hybrid's own full-DEM count: %.1fx)" %
      (dc["rotation_seconds"] * k / max(hc["rotation_seconds"], 1e-9),
       dw * k / max(hc["rotation_particle_steps"], 1), hc.get("rotation_work_ratio", float("nan"))))
dcpu, hcpu = dc.get("rotation_cpu_seconds", float("nan")), hc.get("rotation_cpu_seconds", float("nan"))
print("  rotation CPU seconds (load-independent): dem %.1f x %.3g = %.1f, hybrid %.1f: ratio %.1fx" %
      (dcpu, k, dcpu * k, hcpu, dcpu * k / max(hcpu, 1e-9)))
print("  wall per particle-step: dem %.3g us, hybrid %.3g us (rotation)" %
      (1e6 * dc["rotation_seconds"] / max(dw, 1), 1e6 * hc["rotation_seconds"] / max(hc["rotation_particle_steps"], 1)))
print("  settling (shared, both engines): dem whole-run minus rotation %.1f s, hybrid %.1f s" %
      (dc["wall_seconds"] - dc["rotation_seconds"], hc["wall_seconds"] - hc["rotation_seconds"]))
PY2
fi
[[ " $PARTS " == *" fractions "* ]] || exit 0
# (the identical-species scene in a 4 cm drum: the dem fill cannot place the
# 3:1 bidisperse bed above f = 0.6)
echo "fraction of particles in DEM per avalanche (identical 1.5 mm spheres, R = 4 cm, boundary layer 6):"
for f in 0.3 0.4 0.6 0.75; do
  python3 - "$f" <<'PY' > "$OUT/frac-$f.json"
import json, sys
s = json.load(open("schema/examples/hybrid-identical-side-by-side.json"))
s["container"]["radius"] = 0.04
s["fill"]["level"] = float(sys.argv[1])
s["rotation"]["revolutions"] = 0.15
s["outputs"] = ["lacey"]
print(json.dumps(s))
PY
  $BIN run "$OUT/frac-$f.json" --threads "$THREADS" > "$OUT/frac-$f.out"
  python3 - "$OUT/frac-$f.out" "$f" <<'PY'
import json, sys
h = json.load(open(sys.argv[1])); y = h["summary"]["hybrid"]
print("  f = %s: %d particles, %d avalanches, mobile %.3f (1/%.1f), shell %.3f, wall %.1f s" %
      (sys.argv[2], h["cost"]["particles"], y["avalanches"], y["dem_fraction_mean"],
       1 / max(y["dem_fraction_mean"], 1e-9), y["shell_fraction_mean"], h["cost"]["wall_seconds"]))
PY
done
echo "load: $(uptime)"

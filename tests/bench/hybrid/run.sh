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
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-0.5}
PARTS=${PARTS:-"speed fractions"}
THREADS=${2:-1}
BIN=${BIN:-build/tumbler}
OUT=build/bench-hybrid
mkdir -p "$OUT"
echo "load: $(uptime)"
python3 - "$REVS" <<'PY' > "$OUT/speed-hybrid.json"
import json, sys
s = json.load(open("schema/examples/hybrid-identical-side-by-side.json"))
s["rotation"]["revolutions"] = float(sys.argv[1])
s["outputs"] = ["lacey"]
print(json.dumps(s))
PY
python3 - "$OUT/speed-hybrid.json" <<'PY' > "$OUT/speed-dem.json"
import json, sys
s = json.load(open(sys.argv[1]))
s["engine"] = "dem"
for k in ("material", "hybrid", "initial"):
    s.pop(k, None)
print(json.dumps(s))
PY
if [[ " $PARTS " == *" speed "* ]]; then
$BIN run "$OUT/speed-dem.json" --threads "$THREADS" > "$OUT/speed-dem.out"
$BIN run "$OUT/speed-hybrid.json" --threads "$THREADS" > "$OUT/speed-hybrid.out"
python3 - "$OUT" "$REVS" <<'PY'
import json, sys
o = sys.argv[1]
d = json.load(open(o + "/speed-dem.out")); h = json.load(open(o + "/speed-hybrid.out"))
dc, hc = d["cost"], h["cost"]
print("speed: %d particles, %s revolutions at 1 rpm" % (hc["particles"], sys.argv[2]))
print("  dem    particles %d  wall %.1f s  rotation %.1f s  rotation particle-steps %.3g" %
      (dc["particles"], dc["wall_seconds"], dc["rotation_seconds"], dc["rotation_steps"] * dc["particles"]))
print("  hybrid particles %d  wall %.1f s  rotation %.1f s  rotation particle-steps %.3g  avalanches %d  dem_fraction_mean %.3f" %
      (hc["particles"], hc["wall_seconds"], hc["rotation_seconds"], hc["rotation_particle_steps"],
       h["summary"]["hybrid"]["avalanches"], h["summary"]["hybrid"]["dem_fraction_mean"]))
print("  ratio dem/hybrid: rotation wall %.1fx, rotation work %.1fx, whole run (with the shared settling) %.1fx" %
      (dc["rotation_seconds"] / max(hc["rotation_seconds"], 1e-9),
       dc["rotation_steps"] * dc["particles"] / max(hc["rotation_particle_steps"], 1),
       dc["wall_seconds"] / max(hc["wall_seconds"], 1e-9)))
PY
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

#!/usr/bin/env bash
# Boundary-layer convergence of the hybrid (tests/bench/README.md, "hybrid"):
# the Figure 18 scene at f = 0.4 with boundary_layer = 2, 4, 6, 8, 12 mean
# diameters, same seed; final segregation index and Lacey index, their change
# against the widest layer, wall time and DEM work.
# Usage: tests/bench/hybrid/bl.sh [REVOLUTIONS] [FILL] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-0.5}
FILL=${2:-0.4}
THREADS=${3:-1}
RADIUS=${RADIUS:-0.04}
OUT=build/bench-hybrid/bl-R${RADIUS:-0.04}
mkdir -p "$OUT"
echo "load: $(uptime)"
for bl in 2 4 6 8 12; do
  python3 - "$bl" "$REVS" "$FILL" "$RADIUS" <<'PY' > "$OUT/bl$bl.json"
import json, sys
s = json.load(open("schema/examples/hybrid-segregation-slab.json"))
s["hybrid"]["boundary_layer"] = float(sys.argv[1])
s["rotation"]["revolutions"] = float(sys.argv[2])
s["fill"]["level"] = float(sys.argv[3])
s["container"]["radius"] = float(sys.argv[4])
s["outputs"] = ["segregation", "lacey"]
print(json.dumps(s))
PY
  ${BIN:-build/tumbler} run "$OUT/bl$bl.json" --threads "$THREADS" > "$OUT/bl$bl.out"
done
python3 - "$OUT" <<'PY'
import json, sys
o = sys.argv[1]
r = {bl: json.load(open("%s/bl%d.out" % (o, bl))) for bl in (2, 4, 6, 8, 12)}
ref = r[12]["summary"]
print("boundary_layer  segregation_final  |error|  lacey_final  |error|  dem_fraction  wall s  rotation work")
for bl, d in r.items():
    s = d["summary"]; h = s["hybrid"]
    print("%2d  %.4f  %.4f  %.4f  %.4f  %.3f  %.1f  %.3g" % (bl, s["segregation_final"],
          abs(s["segregation_final"] - ref["segregation_final"]), s["lacey_final"],
          abs(s["lacey_final"] - ref["lacey_final"]), h["dem_fraction_mean"],
          d["cost"]["wall_seconds"], d["cost"]["rotation_particle_steps"]))
PY
echo "load: $(uptime)"

#!/usr/bin/env bash
# The geometric engine on the containers of run.sh (after it), with what the
# hybrid's DEM avalanches showed in each: the settled fill (mass fraction)
# and the step delta = the mean measured wedge angle (summary.hybrid.
# wedge_angle_mean_deg), delta_spread = the standard deviation of the wedge
# angle series (at least 0.5 degree). Circle of the same radius, 160 cells,
# core output; core share at the hybrid's revolutions and at LONG. Prints the
# core at REVOLUTIONS relative to the circle for both engines.
# Usage: tests/bench/hybrid_nc/geo.sh [REVOLUTIONS=2] [LONG=40]
#   RADIUS, FILL as run.sh (they name its output directory), BIN, CASES
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-2}
LONG=${2:-40}
RADIUS=${RADIUS:-0.025}
FILL=${FILL:-0.75}
BIN=${BIN:-build/tumbler}
CASES=${CASES:-circle out3 out4 star_cw star_ccw}
OUT=build/bench-hybrid-nc/R$RADIUS-f$FILL
for c in $CASES; do
  for n in "$REVS" "$LONG"; do
    python3 - "$OUT/hybrid-$c-s1.out" "$OUT/hybrid-$c-s1.json" "$n" <<'PY' > "$OUT/geo-$c-$n.json"
import json, sys, statistics as stt
r, h, revs = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), float(sys.argv[3])
w = [p[1] for p in r["series"]["wedge_angle"]["points"] if p[1] > 0.5]  # avalanches that flowed
c = dict(h["container"]); c.pop("length", None)
if c["shape"] == "slab": c["shape"] = "circle"
s = {"engine": "geometric", "container": c, "fill": {"mass_fraction": r["fill"]["mass_fraction"]},
     "rotation": {"revolutions": revs, "direction": h["rotation"]["direction"]},
     "resolution": {"cells": 160},
     "material": {"delta": stt.mean(w), "delta_spread": max(0.5, stt.pstdev(w))},
     "seed": 1, "outputs": ["core"]}
print(json.dumps(s))
PY
    nice -n 10 "$BIN" run "$OUT/geo-$c-$n.json" > "$OUT/geo-$c-$n.out"
  done
done
python3 - "$OUT" "$REVS" "$LONG" "$CASES" <<'PY'
import json, sys
o, revs, long_, cases = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4].split()
def at(r, x):
    v = None
    for px, py in r["series"]["core"]["points"]:
        if px <= x + 1e-9: v = py
    return v
res = {}
for c in cases:
    h = json.load(open(f"{o}/hybrid-{c}-s1.out"))
    g = json.load(open(f"{o}/geo-{c}-{revs:g}.out"))
    gl = json.load(open(f"{o}/geo-{c}-{long_}.out"))
    res[c] = (h, g, gl)
print("%-9s %6s %7s %9s %9s %9s %9s %9s %9s" % ("case", "fill", "delta", "hyb@N", "hyb/circ", "geo@N", "geo/circ", "geo@LONG", "geoL/circ"))
hc, gc, glc = (at(res["circle"][0], revs), at(res["circle"][1], revs),
               at(res["circle"][2], float(long_))) if "circle" in res else (None, None, None)
for c in cases:
    h, g, gl = res[c]
    m = json.load(open(f"{o}/geo-{c}-{revs:g}.json"))["material"]
    a, b, d = at(h, revs), at(g, revs), at(gl, float(long_))
    f = lambda x, y: "%.3f" % (x / y) if y else "-"
    print("%-9s %6.3f %4.1f+-%-3.1f %7.3f %9s %9.3f %9s %9.3f %9s" % (c, h["fill"]["mass_fraction"], m["delta"], m["delta_spread"], a, f(a, hc), b, f(b, gc), d, f(d, glc)))
PY
PLOT=build/tests/bench/hybrid_nc/bench_hybrid_nc_plot
if [ -x "$PLOT" ]; then
  args=()
  for c in $CASES; do args+=("geometric $c=$OUT/geo-$c-$LONG.out"); done
  "$PLOT" "$OUT/geo-nc-core.png" core 0 0.5 "geometric, fill and wedge angles of the hybrid runs: core share" "${args[@]}"
  echo "figure: $OUT/geo-nc-core.png"
fi

#!/usr/bin/env bash
# The hybrid in non-convex containers (issue #10's DEM bench, issue #9's
# "the hybrid accepts non-convex profiles"): core fraction against
# revolutions in a quasi-2-D slab drum (RADIUS, default 2.5 cm; 1.5 mm
# spheres, one layer of 3.2 mm) with 3 and 4 outward baffles and a bent star
# turned both ways, next to the plain circle, at a settled fill FILL
# (default 0.75: at 0.6 the circle's core is gone within 0.6 revolution at
# R = 2 cm, see the README); plus a short stretch
# of full dem on 3 outward baffles as a check of the hybrid, and the
# geometric engine (bench_geo_nonconvex, same containers) at the same
# revolutions. The containers are those of bench_geo_nonconvex scaled to
# RADIUS (baffles 0.25 R deep, 0.2 R wide; star: 5 arms, inner radius
# 0.6 R, bend 30 degrees). Particle counts, not a mass fraction: the
# reader's count for a mass fraction assumes a 3-D packing, which a one-layer
# slab does not reach (asked 0.6, settled 0.36); per case count = k FILL
# (RADIUS / 2 cm)^2 with k from settled R = 2 cm beds (circle 650 -> 0.598,
# 3 out 690 -> 0.605, 4 out 690 -> 0.585; the star from R = 2.5 cm, 759 ->
# 0.810, k = 597, not linear in the fill: arms below the surface); the settled
# fill is reported. tests/bench/README.md, "hybrid in non-convex containers".
# Usage: tests/bench/hybrid_nc/run.sh [REVOLUTIONS=2] [SEEDS=1] [DEM_REVS=0.1]
#   BIN (default build/tumbler), CASES (default "circle out3 out4 star_cw star_ccw"),
#   HYBRID=0, DEM=0 keep the hybrid / dem results already there, GEOBENCH=0 skips
#   bench_geo_nonconvex (summary only)
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-2}
SEEDS=${2:-1}
DEM_REVS=${3:-0.1}
RADIUS=${RADIUS:-0.025}
FILL=${FILL:-0.75}
BIN=${BIN:-build/tumbler}
CASES=${CASES:-circle out3 out4 star_cw star_ccw}
OUT=build/bench-hybrid-nc/R$RADIUS-f$FILL
mkdir -p "$OUT"
echo "load: $(uptime)"
scene() { # CASE REVS SEED ENGINE
  python3 - "$@" "$RADIUS" "$FILL" <<'PY'
import json, sys
case, revs, seed, engine = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
R, fill = float(sys.argv[5]), float(sys.argv[6])
cont = {"shape": "slab", "radius": R, "length": 0.0032}
k = {"circle": 650 / 0.598, "out3": 690 / 0.605, "out4": 690 / 0.585}.get(case, 597)
count = int(round(k * fill * (R / 0.02) ** 2))
d = "cw"
if case in ("out3", "out4"):
    cont["baffles"] = {"count": int(case[3]), "depth": 0.25, "width": 0.2}
if case.startswith("star"):
    cont = {"shape": "bent_star", "radius": R, "length": 0.0032, "arms": 5,
            "inner_radius": 0.6 * R, "bend": 30}
    d = "cw" if case == "star_cw" else "ccw"
s = {"engine": engine,
     "species": [{"name": "a", "radius": 0.00075, "density": 2500, "youngs_modulus": 1e6,
                  "restitution": 0.5, "friction": 0.5, "count": count}],
     "container": cont, "rotation": {"rpm": 1, "revolutions": revs, "direction": d},
     "dem": {"settle": {"max_time": 0.3}, "series_points": max(20, int(20 * revs))},
     "outputs": ["core", "repose_angle", "snapshots"],
     "snapshots": {"revolutions": [0, revs]}, "seed": seed}
if engine == "hybrid":
    s["material"] = {"dynamic_angle": 29, "static_angle": 24}
print(json.dumps(s))
PY
}
for seed in $(seq 1 "$SEEDS"); do
  for c in $CASES; do
    [ "${HYBRID:-1}" = 0 ] && continue
    f="$OUT/hybrid-$c-s$seed"
    scene "$c" "$REVS" "$seed" hybrid > "$f.json"
    /usr/bin/time -f "%U %S" -o "$f.time" nice -n 10 "$BIN" run "$f.json" --threads 1 \
      --artifacts "$f.art" > "$f.out" 2> "$f.err"
    echo "$c seed $seed: done ($(cat "$f.time") CPU s)"
  done
done
if [ "$DEM_REVS" != 0 ] && [ "${DEM:-1}" != 0 ]; then
  f="$OUT/dem-out3-s1"
  scene out3 "$DEM_REVS" 1 dem > "$f.json"
  /usr/bin/time -f "%U %S" -o "$f.time" nice -n 10 "$BIN" run "$f.json" --threads 1 \
    --artifacts "$f.art" > "$f.out" 2> "$f.err"
  echo "dem out3: done ($(cat "$f.time") CPU s)"
fi
echo "load: $(uptime)"
GEO=build/tests/bench/geometric/bench_geo_nonconvex
if [ -x "$GEO" ] && [ "${GEOBENCH:-1}" != 0 ]; then
  echo "geometric (bench_geo_nonconvex 160 $REVS, this build):"
  NC_NOCOST=1 nice -n 10 "$GEO" 160 "$REVS" | tee "$OUT/geo.txt"
  echo "(bench_geo_nonconvex fixes mass fraction 0.6)"
fi
python3 - "$OUT" "$REVS" "$SEEDS" "$DEM_REVS" "$CASES" <<'PY'
import json, sys, os, statistics as stt
o, revs, seeds, drevs, cases = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), sys.argv[5].split()
def load(p):
    return json.load(open(p)) if os.path.exists(p) and os.path.getsize(p) else None
def at(r, x):
    # core share at revolution x (last point at or before x)
    v = None
    for px, py in r["series"]["core"]["points"]:
        if px <= x + 1e-9: v = py
    return v
def cpu(p):
    return sum(map(float, open(p).read().split()))
rows = {}
for c in cases:
    for s in range(1, seeds + 1):
        r = load(f"{o}/hybrid-{c}-s{s}.out")
        if not r: print(c, s, "missing"); continue
        rows.setdefault(c, []).append(r)
def first_below(r, v):
    # first revolution at which the core share is below v (linear between points)
    pts = r["series"]["core"]["points"]
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        if y1 < v <= y0:
            return x0 + (x1 - x0) * (y0 - v) / (y0 - y1) if y0 > y1 else x1
    return float("nan")
print("\n%-9s %6s %6s %5s %6s %6s %6s %6s %6s %7s %7s %7s %6s %6s" % ("case", "parts", "fill", "seed", "c@0.2", "c@0.4", "c@0.6", "c@1", "c@N", "t50", "t10", "avals/r", "dem_fr", "CPU s"))
for c in cases:
    for s, r in enumerate(rows.get(c, []), 1):
        h = r["summary"]["hybrid"]
        print("%-9s %6d %6.3f %5d %6.3f %6.3f %6.3f %6.3f %6.3f %7.3f %7.3f %7.1f %6.3f %6.0f" % (
            c, r["cost"]["particles"], r["fill"]["mass_fraction"], s, at(r, 0.2), at(r, 0.4), at(r, 0.6),
            at(r, 1), at(r, revs), first_below(r, 0.5), first_below(r, 0.1),
            h["avalanches"] / revs, h["dem_fraction_mean"], cpu(f"{o}/hybrid-{c}-s{s}.time")))
print("t50, t10: revolution at which the core share first falls below 0.5, 0.1")
d = load(f"{o}/dem-out3-s1.out")
if d:
    hy = rows["out3"][0]
    print("\nfull dem check, 3 outward, seed 1, %g revolution:" % drevs)
    print("%-8s %8s %8s %8s %8s %8s" % ("engine", "core@1/4", "core@1/2", "core@end", "repose", "CPU s"))
    for name, r in (("dem", d), ("hybrid", hy)):
        # the mean surface angle over the second half of the stretch
        rep = [p[1] for p in r["series"]["repose_angle"]["points"] if drevs / 2 < p[0] <= drevs + 1e-9]
        print("%-8s %8.3f %8.3f %8.3f %8.1f %8s" % (name, at(r, drevs / 4), at(r, drevs / 2), at(r, drevs),
              stt.mean(rep) if rep else float("nan"), "%.0f" % cpu(f"{o}/dem-out3-s1.time") if name == "dem" else "-"))
    print("dem core:", [(round(x, 3), round(y, 3)) for x, y in d["series"]["core"]["points"]])
    print("dem surface angle:", [(round(x, 3), round(y, 1)) for x, y in d["series"]["repose_angle"]["points"]])
PY
PLOT=build/tests/bench/hybrid_nc/bench_hybrid_nc_plot
if [ -x "$PLOT" ]; then
  args=()
  for seed in $(seq 1 "$SEEDS"); do
    for c in $CASES; do args+=("hybrid $c=$OUT/hybrid-$c-s$seed.out"); done
  done
  [ -s "$OUT/dem-out3-s1.out" ] && args+=("full dem out3=$OUT/dem-out3-s1.out")
  "$PLOT" "$OUT/hybrid-nc-core.png" core 0 1 "hybrid, slab R = $RADIUS m, fill $FILL: core share" "${args[@]}"
  echo "figure: $OUT/hybrid-nc-core.png"
fi

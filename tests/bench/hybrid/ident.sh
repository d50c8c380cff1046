#!/usr/bin/env bash
# Identical particles (two mechanically identical 1.5 mm species side by side,
# quasi-2-D slab drum): hybrid against full dem, Lacey index against
# revolutions, SEEDS seeds each, and both mixing rates against the geometric
# engine's at the same fill (tests/bench/README.md, "hybrid", identical
# particles). The rate is the least-squares fit of
#   y(n) = y_inf - (y_inf - y0) exp(-k n),  n in revolutions,
# k per revolution, to every series point, the same for every engine.
#
# Seeds: with the default lattice fill a bed of identical spheres is the same
# bed whatever the seed (the seed only shuffles the species over the sites,
# and side_by_side recolours them), so runs of different seeds are identical
# (ctest dem_layout). The runs here use fill.method "pour": the particles
# start from a jittered loose lattice with random velocities, so the seed
# changes the packing, and the seed spread is a real run-to-run spread.
#
# The geometric engine gets the same measure (its grid Lacey index: sample
# cells of the DEM's side, 3 diameters, and the DEM's particles per sampled
# cell for the random-mixture variance) and the angles the hybrid's DEM
# avalanches showed: dynamic angle = the trigger, delta = the mean measured
# surface drop per avalanche that flowed (a drop of a degree or more, and its
# spread), and a second run with delta = 360 deg / (avalanches that flowed
# per revolution), the turn per avalanche. In a circle the dynamic angle
# itself does not matter (the bed only turns), only delta.
#
# Usage: tests/bench/hybrid/ident.sh [REVOLUTIONS] [SEEDS] [FILL]
#   RADIUS (m, 0.03), RPM (2), DEM_REVS (REVOLUTIONS; 0: no full dem),
#   GEO_REVS (3 x REVOLUTIONS), STAGES ("hybrid dem geo report plot"), BIN,
#   THREADS (full dem, 2; its results do not depend on it), FIRST_SEED (1),
#   ANGLES: "material" (the example's 29/24, files hybrid-s*) or "calibrated"
#   (no material angles: the hybrid's own tilt test, files hybridcal-s*)
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-1}
SEEDS=${2:-2}
FILL=${3:-0.3}
RADIUS=${RADIUS:-0.03}
RPM=${RPM:-2}
DEM_REVS=${DEM_REVS:-$REVS}
GEO_REVS=${GEO_REVS:-$(python3 -c "print(3 * $REVS)")}
STAGES=${STAGES:-hybrid dem geo report plot}
BIN=${BIN:-build/tumbler}
OUT=build/bench-hybrid/ident-R$RADIUS-f$FILL-rpm$RPM
mkdir -p "$OUT"
echo "load: $(uptime)"
ANGLES=${ANGLES:-material}
HY=hybrid
[ "$ANGLES" = calibrated ] && HY=hybridcal
scene() { # engine seed revs
  python3 - "$1" "$2" "$3" "$FILL" "$RADIUS" "$RPM" "$ANGLES" <<'PY'
import json, sys
eng, seed, revs, fill, radius, rpm = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
angles = sys.argv[7]
s = json.load(open("schema/examples/hybrid-identical-side-by-side.json"))
s["engine"] = eng
s["container"]["radius"] = radius
s["fill"] = {"level": fill, "method": "pour"}
s["rotation"] = {"rpm": rpm, "revolutions": revs}
s["dem"] = {"settle": {"max_time": 0.4}, "series_points": 40}
s["outputs"] = ["lacey", "repose_angle"]
s["seed"] = seed
if eng == "dem" or angles == "calibrated": del s["material"]
print(json.dumps(s))
PY
}
for seed in $(seq "${FIRST_SEED:-1}" "$SEEDS"); do
  if [[ " $STAGES " == *" hybrid "* ]]; then
    scene hybrid "$seed" "$REVS" > "$OUT/$HY-s$seed.json"
    nice -n 10 $BIN run "$OUT/$HY-s$seed.json" --threads 1 > "$OUT/$HY-s$seed.out"
    echo "$HY seed $seed done $(date +%T)"
  fi
done
for seed in $(seq "${FIRST_SEED:-1}" "$SEEDS"); do
  if [[ " $STAGES " == *" dem "* ]] && [ "$DEM_REVS" != 0 ]; then
    scene dem "$seed" "$DEM_REVS" > "$OUT/dem-s$seed.json"
    nice -n 10 $BIN run "$OUT/dem-s$seed.json" --threads ${THREADS:-2} > "$OUT/dem-s$seed.out"
    echo "dem seed $seed done $(date +%T)"
  fi
done
if [[ " $STAGES " == *" geo "* ]]; then
  # the geometric scenes from the hybrid's measured avalanches and the dem
  # bed's sample cells
  python3 - "$OUT" "$GEO_REVS" "$FILL" "$RADIUS" "$HY" <<'PY'
import json, sys, glob, math, statistics as st
o, revs, fill, R = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
hs = [json.load(open(p)) for p in sorted(glob.glob(o + "/" + sys.argv[5] + "-s*.out"))]
print("geometric delta from %d %s runs" % (len(hs), sys.argv[5]))
def done(p):
    try: return json.load(open(p))
    except Exception: return None  # still running
ref = [x for x in map(done, sorted(glob.glob(o + "/dem-s*.out")) + sorted(glob.glob(o + "/hybrid*-s*.out"))) if x]
d = ref[0]
# the avalanches that flowed (a surface drop of a degree or more, the
# hybrid's own criterion): a triggered wedge that does not move is no
# avalanche of the geometric model
w = [p[1] for h in hs for p in h["series"]["wedge_angle"]["points"] if p[1] >= 1.0]
aval_per_rev = st.mean(sum(1 for p in h["series"]["wedge_angle"]["points"] if p[1] >= 1.0) / h["series"]["lacey"]["points"][-1][0] for h in hs)
dyn = hs[0]["summary"]["hybrid"]["dynamic_angle"]
dm, ds = st.mean(w), st.stdev(w)
# the dem Lacey sample: cubes of 3 diameters through the slab's depth; its
# particles per sampled cell from the settled bed's count and area
diam = 2 * 0.00075
cell = 3 * diam
n = d["cost"]["particles"]
area = d["fill"]["mass_fraction"] * math.pi * R * R
ppc = n * cell * cell / area
base = json.load(open("schema/examples/geometric-circle.json"))
base["container"] = {"shape": "circle", "radius": R}
# the fill the DEM bed reached (the pour settles below the level asked)
mf = st.mean(h["fill"]["mass_fraction"] for h in hs)
base["fill"] = {"mass_fraction": round(mf, 4)}
base["rotation"] = {"direction": "ccw", "revolutions": revs}
base["outputs"] = ["interface", "lacey"]
base["lacey"] = {"cell": cell, "particles_per_cell": round(ppc, 3)}
base["resolution"] = {"cells": 256}
info = {"mass_fraction": mf, "wedge_mean": dm, "wedge_sd": ds, "avalanches_per_rev": aval_per_rev, "dynamic": dyn,
        "cell": cell, "particles_per_cell": ppc}
for name, delta, spread in (("measured", dm, ds), ("turn", 360 / aval_per_rev, 0.0)):
    s = json.loads(json.dumps(base))
    s["material"] = {"dynamic_angle": dyn, "static_angle": dyn - delta, "delta_spread": spread}
    json.dump(s, open(f"{o}/geo-{sys.argv[5]}-{name}.json", "w"))
json.dump(info, open(o + "/geo-" + sys.argv[5] + "-info.json", "w"))
print("geometric from the hybrid: %s" % json.dumps(info))
PY
  for g in measured turn; do nice -n 10 $BIN run "$OUT/geo-$HY-$g.json" > "$OUT/geo-$HY-$g.out"; done
fi
if [[ " $STAGES " == *" report "* ]]; then
python3 - "$OUT" <<'PY'
import json, sys, math, glob, statistics as stt
o = sys.argv[1]
def fit(x, y):
    # y = a + b exp(-k x): linear least squares in (a, b) for each k on a
    # log grid, then golden-section refinement around the best
    def sse(k):
        e = [math.exp(-k * t) for t in x]; n = len(x)
        se, see, sy, sey = sum(e), sum(v * v for v in e), sum(y), sum(v * w for v, w in zip(e, y))
        det = n * see - se * se
        if abs(det) < 1e-300: return float("inf"), 0, 0
        b = (n * sey - se * sy) / det; a = (sy - b * se) / n
        return sum((a + b * v - w) ** 2 for v, w in zip(e, y)), a, b
    ks = [10 ** (-3 + 5 * i / 200) for i in range(201)]
    best = min(range(len(ks)), key=lambda i: sse(ks[i])[0])
    lo, hi = ks[max(best - 1, 0)], ks[min(best + 1, len(ks) - 1)]
    for _ in range(60):
        m1, m2 = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
        if sse(m1)[0] < sse(m2)[0]: hi = m2
        else: lo = m1
    k = 0.5 * (lo + hi); s, a, b = sse(k)
    return k, a, a + b, math.sqrt(s / len(x))
def fit1(x, y):
    # the same with the plateau held at 1 (a random mixture): y = 1 + b exp(-k x)
    def sse(k):
        e = [math.exp(-k * t) for t in x]
        b = sum(v * (w - 1) for v, w in zip(e, y)) / sum(v * v for v in e)
        return sum((1 + b * v - w) ** 2 for v, w in zip(e, y))
    ks = [10 ** (-3 + 5 * i / 400) for i in range(401)]
    i = min(range(len(ks)), key=lambda j: sse(ks[j]))
    lo, hi = ks[max(i - 1, 0)], ks[min(i + 1, len(ks) - 1)]
    for _ in range(60):
        m1, m2 = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
        if sse(m1) < sse(m2): hi = m2
        else: lo = m1
    return 0.5 * (lo + hi)
rates, rates1, xmax = {}, {}, 0
for eng in ("dem", "hybrid", "hybridcal"):
    ks, fin, k1s = [], [], []
    for p in sorted(glob.glob(o + "/%s-s*.out" % eng)):
        try: h = json.load(open(p))
        except Exception: print("%s: not finished" % p); continue
        pts = h["series"]["lacey"]["points"]
        k, linf, l0, r = fit([q[0] for q in pts], [q[1] for q in pts])
        k1 = fit1([q[0] for q in pts], [q[1] for q in pts])
        ks.append(k); fin.append(pts[-1][1]); k1s.append(k1); xmax = max(xmax, pts[-1][0])
        rep = h["series"].get("repose_angle", {}).get("points", [])
        rep_m = stt.mean(q[1] for q in rep[1:]) if len(rep) > 1 else float("nan")
        extra = ""
        if eng.startswith("hybrid"):
            hh = h["summary"]["hybrid"]
            extra = ", %d avalanches, wedge %.2f deg" % (hh["avalanches"], hh.get("wedge_angle_mean_deg", float("nan")))
        print("%s %s: %d particles, fill %.3f, Lacey %.3f -> %.3f at %.2f rev, k %.3f/rev (plateau %.3f, rms %.3g), k %.3f with plateau 1, repose mean %.1f deg%s, rotation cpu %.1f s, particle-steps %.3g" %
              (eng, p.split("/")[-1], h["cost"]["particles"], h["fill"]["level"], pts[0][1], pts[-1][1], pts[-1][0], k, linf, r, k1, rep_m, extra,
               h["cost"].get("rotation_cpu_seconds", float("nan")), h["cost"].get("dem_particle_steps", h["cost"].get("steps", 0) * h["cost"]["particles"])))
    if ks:
        sd = lambda v: stt.stdev(v) if len(v) > 1 else float("nan")
        rates[eng] = stt.mean(ks); rates1[eng] = stt.mean(k1s)
        print("%s: final Lacey mean %.3f (spread max-min %.3f, sd %.3f), k mean %.3f (sd %.3f), with plateau 1 %.3f (sd %.3f) over %d seeds" %
              (eng, stt.mean(fin), max(fin) - min(fin), sd(fin), stt.mean(ks), sd(ks), stt.mean(k1s), sd(k1s), len(ks)))
# every run at the revolution all reached (a shorter seed bounds it),
# linearly interpolated in its series
def at(pts, x):
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        if x0 <= x <= x1: return y0 + (y1 - y0) * (x - x0) / (x1 - x0) if x1 > x0 else y1
    return pts[-1][1]
runs = {}
for eng in ("dem", "hybrid", "hybridcal"):
    for p in sorted(glob.glob(o + "/%s-s*.out" % eng)):
        try: pts = json.load(open(p))["series"]["lacey"]["points"]
        except Exception: continue
        runs.setdefault(eng, []).append(pts)
if runs:
    xc = min(r[-1][0] for v in runs.values() for r in v)
    for eng, v in runs.items():
        ys = [at(r, xc) for r in v]
        print("%s at %.3f rev (all runs reached): Lacey %s, mean %.3f, spread max-min %.3f" %
              (eng, xc, " ".join("%.3f" % y for y in ys), stt.mean(ys), max(ys) - min(ys)))
for hy, g in [(h, g) for h in ("hybrid", "hybridcal") for g in ("measured", "turn")]:
    p = o + "/geo-%s-%s.out" % (hy, g)
    try: d = json.load(open(p))
    except Exception: continue
    m = json.load(open(o + "/geo-%s-%s.json" % (hy, g)))["material"]
    for ser in ("lacey", "interface"):
        pts = d["series"][ser]["points"]
        k, a, y0, r = fit([q[0] for q in pts], [q[1] for q in pts])
        # the same window as the particle runs, and the plateau held at 1
        w = [q for q in pts if q[0] <= xmax + 1e-9] if xmax > 0 else pts
        kw, aw, _, _ = fit([q[0] for q in w], [q[1] for q in w])
        k1 = fit1([q[0] for q in w], [q[1] for q in w])
        if ser == "lacey":
            print("  geometric %s over the first %.2f rev: k %.3f (plateau %.3f), %s/geo %.3f, dem/geo %.3f; plateau 1: k %.3f, %s/geo %.3f, dem/geo %.3f" %
                  (ser, xmax, kw, aw, hy, rates.get(hy, float("nan")) / kw, rates.get("dem", float("nan")) / kw, k1, hy,
                   rates1.get(hy, float("nan")) / k1, rates1.get("dem", float("nan")) / k1))
        print("geometric (angles of %s) %-8s dynamic %.2f, delta %.2f +- %.2f deg, %s: %.3f -> %.3f, k %.3f/rev (plateau %.3f, rms %.3g)%s" %
              (hy, g, m["dynamic_angle"], m["dynamic_angle"] - m["static_angle"], m["delta_spread"], ser, pts[0][1], pts[-1][1], k, a, r,
               ", %s/geo %.3f, dem/geo %.3f" % (hy, rates.get(hy, float("nan")) / k, rates.get("dem", float("nan")) / k)))
PY
fi
if [[ " $STAGES " == *" plot "* ]]; then
  # dem red, hybrid blue (bench_hybrid_plot), every seed that finished
  PLOT=build/tests/bench/hybrid/bench_hybrid_plot
  files=$(for f in "$OUT"/dem-s*.out "$OUT"/$HY-s*.out; do python3 -c "import json,sys; json.load(open(sys.argv[1]))" "$f" 2>/dev/null && echo "$f"; done)
  $PLOT "tests/bench/figures/hybrid-ident-R$RADIUS-lacey.png" lacey 0 1 \
    "Lacey, identical 1.5 mm, R $RADIUS m, $RPM rpm: dem red, $HY blue" $files
fi
echo "load: $(uptime)"

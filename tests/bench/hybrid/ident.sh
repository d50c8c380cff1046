#!/usr/bin/env bash
# Identical particles (two mechanically identical species side by side):
# the hybrid's mixing rate against the geometric engine's on the circle at
# the same fill and angles (tests/bench/README.md, "hybrid"). The rate is
# defined the same way for both: the least-squares fit of
#   y(n) = y_inf - (y_inf - y0) exp(-k n),  n in revolutions,
# k per revolution; y is the hybrid's Lacey index (every series point) and
# the geometric engine's interface (after every avalanche: its own fit,
# summary.rate_per_rev, the same model). SEEDS hybrid seeds.
# Usage: tests/bench/hybrid/ident.sh [REVOLUTIONS] [SEEDS] [FILL]
#   RADIUS (m, default 0.03), RPM (default 1), GEO_REVS (default 3 x REVOLUTIONS)
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-2}
SEEDS=${2:-2}
FILL=${3:-0.3}
RADIUS=${RADIUS:-0.03}
RPM=${RPM:-1}
GEO_REVS=${GEO_REVS:-$(python3 -c "print(3 * $REVS)")}
BIN=${BIN:-build/tumbler}
OUT=build/bench-hybrid/ident-R$RADIUS-f$FILL
mkdir -p "$OUT"
echo "load: $(uptime)"
python3 - "$GEO_REVS" "$FILL" "$RADIUS" <<'PY' > "$OUT/geo.json"
import json, sys
h = json.load(open("schema/examples/hybrid-identical-side-by-side.json"))
s = json.load(open("schema/examples/geometric-circle.json"))
s["container"] = {"shape": "circle", "radius": float(sys.argv[3])}
s["fill"] = {"level": float(sys.argv[2])}
s["rotation"] = {"direction": "ccw", "revolutions": float(sys.argv[1])}
s["material"] = h["material"]
s["outputs"] = ["interface", "efficiency"]
print(json.dumps(s))
PY
nice -n 10 $BIN run "$OUT/geo.json" > "$OUT/geo.out"
for seed in $(seq 1 "$SEEDS"); do
  python3 - "$REVS" "$FILL" "$RADIUS" "$seed" "$RPM" <<'PY' > "$OUT/hybrid-s$seed.json"
import json, sys
s = json.load(open("schema/examples/hybrid-identical-side-by-side.json"))
s["rotation"]["revolutions"] = float(sys.argv[1])
s["fill"]["level"] = float(sys.argv[2])
s["container"]["radius"] = float(sys.argv[3])
s["seed"] = int(sys.argv[4])
s["rotation"]["rpm"] = float(sys.argv[5])
s["outputs"] = ["lacey"]
s["dem"]["series_points"] = 60
print(json.dumps(s))
PY
  nice -n 10 $BIN run "$OUT/hybrid-s$seed.json" > "$OUT/hybrid-s$seed.out"
done
python3 - "$OUT" "$SEEDS" <<'PY'
import json, sys, math, glob, statistics as stt
o, seeds = sys.argv[1], int(sys.argv[2])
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
g = json.load(open(o + "/geo.out"))
gs = g["summary"]
pts = g["series"]["interface"]["points"]
kg, ai, a0, rg = fit([p[0] for p in pts], [p[1] for p in pts])
print("geometric (circle, f = %s, %d avalanches): rate_per_rev %.3f (its own fit), refit here %.3f (plateau %.3f, rms %.3g)" %
      (g["fill"]["level"] if "level" in g.get("fill", {}) else "?", gs["avalanches"], gs.get("rate_per_rev", float("nan")), kg, ai, rg))
ks = []
for p in sorted(glob.glob(o + "/hybrid-s*.out")):
    h = json.load(open(p)); pts = h["series"]["lacey"]["points"]
    k, linf, l0, r = fit([q[0] for q in pts], [q[1] for q in pts])
    ks.append(k)
    print("hybrid %s: %d particles, %d avalanches, Lacey %.3f -> %.3f, rate %.3f per rev (plateau %.3f, rms %.3g), rotation cpu %.1f s" %
          (p.split("/")[-1], h["cost"]["particles"], h["summary"]["hybrid"]["avalanches"], pts[0][1], pts[-1][1], k, linf, r,
           h["cost"].get("rotation_cpu_seconds", float("nan"))))
if ks:
    km = stt.mean(ks)
    print("hybrid rate mean %.3f (sd %.3f over %d seeds) vs geometric %.3f: ratio %.3f" %
          (km, stt.stdev(ks) if len(ks) > 1 else float("nan"), len(ks), kg, km / kg if kg else float("nan")))
PY
echo "load: $(uptime)"

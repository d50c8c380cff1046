#!/usr/bin/env bash
# The hybrid at scale (issue 9, "Scale"; tests/bench/README.md, "hybrid"):
# one bed of N identical 1.5 mm spheres (two species side by side, Y = 1 MPa,
# angles given 29/24 so no calibration run), quasi-2-D drum 6 mm thick at
# f = 0.6 and 0.5 rpm, the drum radius chosen so the bed holds about N
# (R = 4 cm holds 4494: R = 0.04 sqrt(N / 4494)). Runs REVOLUTIONS (a part of
# one for huge beds) and prints particles, wall and CPU seconds of the
# settling (full DEM of every particle, once) and of the rotation, peak
# resident memory, and memory per particle: the peak (the settling system)
# and the bed between avalanches (the hybrid's own count), next to what the
# hybrid's and full dem's estimates say one revolution would cost.
# Usage: tests/bench/hybrid/scale.sh N [REVOLUTIONS] [THREADS]
#   SETTLE (s, default 0.3): /dem/settle/max_time
set -euo pipefail
cd "$(dirname "$0")/../../.."
N=${1:?particles}
REVS=${2:-1}
THREADS=${3:-2}
SETTLE=${SETTLE:-0.3}
BIN=${BIN:-build/tumbler}
OUT=build/bench-hybrid/scale-$N
mkdir -p "$OUT"
echo "load: $(uptime)"
python3 - "$N" "$REVS" "$SETTLE" <<'PY' > "$OUT/hybrid.json"
import json, math, sys
n, revs, settle = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
s = json.load(open("schema/examples/hybrid-identical-side-by-side.json"))
s["label"] = "hybrid at scale: about %d identical spheres, one revolution" % n
s["container"]["radius"] = round(0.04 * math.sqrt(n / 4494.0), 4)
s["fill"]["level"] = 0.6
s["rotation"] = {"rpm": 0.5, "revolutions": revs}
s["dem"]["settle"] = {"max_time": settle}
s["outputs"] = ["lacey"]
print(json.dumps(s))
PY
/usr/bin/time -v $BIN run "$OUT/hybrid.json" --threads "$THREADS" --max-seconds 0 > "$OUT/hybrid.out" 2> "$OUT/time.txt" || {
  tail -20 "$OUT/time.txt"; exit 1; }
python3 - "$OUT" "$REVS" <<'PY'
import json, re, sys, math
o, revs = sys.argv[1], float(sys.argv[2])
r = json.load(open(o + "/hybrid.out")); t = open(o + "/time.txt").read()
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1)) * 1024
c, h = r["cost"], r["summary"]["hybrid"]
n = c["particles"]
sc = json.load(open(o + "/hybrid.json"))
print("hybrid: %d particles, R = %g m, f = 0.6, 0.5 rpm, %g revolution(s), threads %s" %
      (n, sc["container"]["radius"], revs, c.get("threads", "?")))
print("  whole run: wall %.0f s, cpu %.0f s; rotation: wall %.0f s, cpu %.0f s; settling (full DEM, once): wall %.0f s" %
      (c["wall_seconds"], c["cpu_seconds"], c["rotation_seconds"], c.get("rotation_cpu_seconds", float("nan")),
       c["wall_seconds"] - c["rotation_seconds"]))
print("  avalanches %d (cut %d), mobile %.3f + shell %.3f of the bed; rotation DEM work %.3g particle-steps, full DEM would do %.3g (%.1fx)" %
      (h["avalanches"], h["avalanches_cut_at_max_time"], h["dem_fraction_mean"], h["shell_fraction_mean"],
       c["rotation_particle_steps"], c.get("full_dem_rotation_particle_steps", float("nan")),
       c.get("full_dem_rotation_particle_steps", float("nan")) / max(c["rotation_particle_steps"], 1)))
print("  memory: peak RSS %.1f MB = %.0f B/particle; bed between avalanches %.0f B/particle; largest DEM system %.1f MB" %
      (rss / 1e6, rss / n, h.get("memory_bytes_per_particle", r["summary"].get("memory_bytes_per_particle", float("nan"))),
       h.get("dem_system_bytes_max", float("nan")) / 1e6))
if revs < 1:
    print("  per revolution, scaled from %g: rotation cpu %.0f s, wall %.0f s" %
          (revs, c.get("rotation_cpu_seconds", float("nan")) / revs, c["rotation_seconds"] / revs))
PY
echo "load: $(uptime)"

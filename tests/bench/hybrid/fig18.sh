#!/usr/bin/env bash
# Paper Figure 18 scenes, full dem against hybrid (tests/bench/README.md,
# "hybrid"): 3:1 bidisperse (small ones 3x denser) in a quasi-2-D drum,
# R = 4 cm, f = 0.4 (~3,000 particles) and f = 0.75 (~6,000), 1 rpm
# (Froude number w^2 R / g = 4.5e-5: avalanching). Soft spheres (Y = 1 MPa)
# so that full DEM is affordable. SEEDS seeds each; segregation and Lacey
# index against revolutions as PNGs in tests/bench/figures, final values as
# a table (mean and spread over seeds, at the end and over the last fifth of
# the run; tests/bench/hybrid/fig18_table.py). Runs already done are kept
# (RERUN=1 redoes them); dem runs checkpoint and resume.
# Usage: tests/bench/hybrid/fig18.sh [REVOLUTIONS] [SEEDS] [FILLS] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/../../.."
REVS=${1:-0.5}
SEEDS=${2:-4}
FILLS=${3:-"0.4 0.75"}
THREADS=${4:-1}
RADIUS=${RADIUS:-0.04}   # a smaller drum (fewer particles) for a quick run
BIN=${BIN:-build/tumbler}
PLOT=build/tests/bench/hybrid/bench_hybrid_plot
OUT=build/bench-hybrid/fig18-R${RADIUS:-0.04}
mkdir -p "$OUT" tests/bench/figures
echo "load: $(uptime)"
for f in $FILLS; do
  for seed in $(seq 1 "$SEEDS"); do
    for eng in dem hybrid; do
      python3 - "$f" "$seed" "$eng" "$REVS" "$RADIUS" <<'PY' > "$OUT/$eng-f$f-s$seed.json"
import json, sys
s = json.load(open("schema/examples/hybrid-segregation-slab.json"))
f, seed, eng, revs = float(sys.argv[1]), int(sys.argv[2]), sys.argv[3], float(sys.argv[4])
s["engine"] = eng
s["fill"]["level"] = f
s["seed"] = seed
s["rotation"]["revolutions"] = revs
s["container"]["radius"] = float(sys.argv[5])
s["outputs"] = ["segregation", "lacey", "snapshots"]
s["dem"]["series_points"] = 25
if eng == "dem":
    s.pop("hybrid", None)
print(json.dumps(s))
PY
      # dem runs checkpoint every 2 min: a run cut short resumes where it was
      ck=()
      [ "$eng" = dem ] && ck=(--checkpoint "$OUT/$eng-f$f-s$seed.ckpt" --checkpoint-every 120)
      [ -s "$OUT/$eng-f$f-s$seed.out" ] && [ "${RERUN:-0}" = 0 ] && continue   # done before
      $BIN run "$OUT/$eng-f$f-s$seed.json" --threads "$THREADS" --artifacts "$OUT/art-$eng-f$f-s$seed" \
        --max-seconds 0 "${ck[@]}" > "$OUT/$eng-f$f-s$seed.out"
    done
  done
  files=$(ls "$OUT"/*-f$f-s*.out)
  $PLOT tests/bench/figures/hybrid-fig18-R$RADIUS-f$f-segregation.png segregation -0.2 0.8 \
    "f = $f: segregation, full dem (red) vs hybrid (blue)" $files
  $PLOT tests/bench/figures/hybrid-fig18-R$RADIUS-f$f-lacey.png lacey 0 1.2 \
    "f = $f: Lacey index, full dem (red) vs hybrid (blue)" $files
done
python3 tests/bench/hybrid/fig18_table.py "$OUT" $FILLS
echo "load: $(uptime)"

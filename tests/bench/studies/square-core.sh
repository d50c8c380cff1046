#!/bin/bash
# The boundary layer from dem runs of a square drum (issue 13, paper Figure 14):
# quasi-2-D square prism (circumradius 25 mm, 2.2 mm deep, 1 mm spheres), beds
# of COUNTS particles (fill levels ~0.6..0.9; the fill estimate cannot place
# them: lattice room 2178), REVS revolutions each with the `core` output, run
# as jobs of a daemon (one worker, niced, one thread: one long process), then
# the boundary_layer_fit study reading (fill.level, summary.core_fraction)
# from those jobs.
#   bash tests/bench/studies/square-core.sh [REVS=2] [COUNTS="1433 1672 1910 2150"] [FRICTION=0.5] [PORT]
# With PORT, the jobs go to a daemon already listening there (queued behind
# its jobs); else one is started.
set -e
cd "$(dirname "$0")/../../.."
REVS=${1:-2}
COUNTS=${2:-"1433 1672 1910 2150"}
MU=${3:-0.5}
PORT=${4:-}
OUT=build/bench-square-core
mkdir -p $OUT
uptime
if [ -z "$PORT" ]; then
  PORT=18932
  rm -f $OUT/bench.db*
  build/tumbler serve --listen 127.0.0.1:$PORT --db $OUT/bench.db --workers 1 --threads-per-job 1 \
    > $OUT/serve.log 2>&1 &
  PID=$!
  trap 'kill $PID 2>/dev/null' EXIT
  for i in $(seq 50); do curl -sf localhost:$PORT/health > /dev/null && break; sleep 0.2; done
fi
post() { curl -sf -XPOST localhost:$PORT/jobs -H 'Content-Type: application/json' --data-binary @"$1" |
         python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])'; }
wait_job() {
  while :; do
    S=$(curl -sf localhost:$PORT/jobs/$1 | python3 -c 'import json, sys; print(json.load(sys.stdin)["status"])')
    case "$S" in successful|failed|dismissed) echo $S; return ;; esac
    sleep 10
  done
}
IDS=""
for n in $COUNTS; do
  cat > $OUT/scene-$n.json <<JSON
{"engine": "dem", "label": "square drum core, $n spheres",
 "species": [{"name": "spheres", "radius": 0.0005, "density": 2500, "youngs_modulus": 1e5,
              "restitution": 0.5, "friction": $MU, "count": $n}],
 "container": {"shape": "regular_polygon", "sides": 4, "radius": 0.025, "length": 0.0022},
 "fill": {"method": "lattice"}, "rotation": {"rpm": 40, "revolutions": $REVS},
 "dem": {"contact_steps": 16, "settle": {"max_time": 0.4}, "series_points": 20},
 "outputs": ["core", "repose_angle"], "seed": 5}
JSON
  IDS="$IDS $(post $OUT/scene-$n.json)"
done
echo "jobs:$IDS"
JL=""
for id in $IDS; do
  echo "$id $(wait_job $id)"
  curl -sf localhost:$PORT/jobs/$id/results > $OUT/result-$id.json
  python3 -c "
import json; d = json.load(open('$OUT/result-$id.json'))
print('  count %d fill %.4f core_fraction %.5f core_bed_fraction %.4f repose %.2f deg, cpu %.0f s' % (d['summary']['particles'], d['fill']['level'], d['summary']['core_fraction'], d['summary']['core_bed_fraction'], d['summary'].get('repose_angle_deg', float('nan')), d['cost']['cpu_seconds']))"
  JL="$JL${JL:+, }\"$id\""
done
cat > $OUT/fit.json <<JSON
{"study": "boundary_layer_fit", "label": "boundary layer from dem square-drum cores",
 "scene": {"engine": "geometric", "container": {"shape": "regular_polygon", "sides": 4, "radius": 0.025},
           "rotation": {"revolutions": 1}, "material": {"dynamic_angle": 30, "static_angle": 25},
           "resolution": {"cells": 256}, "outputs": ["core"]},
 "particle_diameter": 0.001, "range": [0, 15], "jobs": [$JL]}
JSON
FIT=$(post $OUT/fit.json)
echo "fit $FIT $(wait_job $FIT)"
curl -sf localhost:$PORT/jobs/$FIT/results > $OUT/fit-result.json
python3 -c "
import json; b = json.load(open('$OUT/fit-result.json'))['study']['boundary_layer']
print('boundary layer %.3f diameters, interval %s, rms misfit %s' % (b['diameters'], b['interval'], b['rms_misfit']))
for p in b['points']: print('  fill %.4f core %.5f model %.5f' % (p['fill'], p['core_fraction'], p['model']))"
uptime

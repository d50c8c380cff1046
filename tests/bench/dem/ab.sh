#!/usr/bin/env bash
# Two builds of the dem engine side by side: alternates the previous and the
# new build's dem_run at 1 and 2 threads on one scene, so that both see the
# same machine (the host's other tenants move absolute figures by 5-10 %; only
# ratios from the same loop compare). Prints particle-steps per second of the
# turning phase and the two-thread speed-up of each build, one line a rep.
#   tests/bench/dem/ab.sh OLD_BUILD NEW_BUILD [SCENE] [REPS]
# e.g. git worktree add /tmp/old HEAD~1 && cmake -S /tmp/old -B /tmp/old/b \
#        -DCMAKE_BUILD_TYPE=RelWithDebInfo && cmake --build /tmp/old/b --target dem_run
#      tests/bench/dem/ab.sh /tmp/old/b build tests/bench/dem/drum-lammps.json 3
# OMP_WAIT_POLICY is passive unless set (POLICY=unset leaves libgomp's default).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
old=$(realpath "$1")/tests/bench/dem/dem_run
new=$(realpath "$2")/tests/bench/dem/dem_run
scene=${3:-$here/drum-lammps.json}
reps=${4:-3}
policy=${POLICY:-passive}
for b in "$old" "$new"; do [ -x "$b" ] || { echo "no $b: build the dem_run target" >&2; exit 2; }; done
out=$(mktemp /tmp/tumbler-ab-XXXXXX.json)
trap 'rm -f "$out" "$out.cpu"' EXIT

rate() { # binary threads: particle-steps per second while turning
  if [ "$policy" = unset ]; then env -u OMP_WAIT_POLICY "$1" "$scene" "$2" > "$out"
  else OMP_WAIT_POLICY=$policy "$1" "$scene" "$2" > "$out"; fi
  python3 -c "import json,sys; c=json.load(open(sys.argv[1]))['cost']; print('%.4g' % (c['rotation_steps'] * c['particles'] / c['rotation_seconds']))" "$out"
  # per CPU second of the process (less sensitive to other tenants), kept aside
  python3 -c "import json,sys; c=json.load(open(sys.argv[1]))['cost']; print('%.4g' % (c['rotation_steps'] * c['particles'] / c['rotation_cpu_seconds']))" "$out" >> "$out.cpu"
}
cpu_last() { tail -1 "$out.cpu"; }

echo "# dem A/B: $(date -u +%FT%TZ), $(basename "$scene"), OMP_WAIT_POLICY=$policy, load $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq 1 "$reps"); do
  o1=$(rate "$old" 1); oc=$(cpu_last); o2=$(rate "$old" 2); n1=$(rate "$new" 1); nc=$(cpu_last)
  n2=$(rate "$new" 2)
  python3 -c "import sys; o1,o2,n1,n2,oc,nc=map(float,sys.argv[1:7]); print(f'rep {sys.argv[7]}: previous {o1:.4g} -> {o2:.4g} = {o2/o1:.2f}x | new {n1:.4g} -> {n2:.4g} = {n2/n1:.2f}x | one thread new/previous {n1/o1:.3f} (per CPU second {nc:.4g} / {oc:.4g} = {nc/oc:.3f})')" "$o1" "$o2" "$n1" "$n2" "$oc" "$nc" "$r"
done
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"

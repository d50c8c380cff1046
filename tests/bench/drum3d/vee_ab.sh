#!/bin/bash
# V-blender before and after the two-pile model (issue #10): the example
# scene and fills 0.3 / 0.5 / 0.7 (side_by_side load, radial interface per
# revolution) through a reference `tumbler` (main: one straight surface per
# slice) and this one; prints the interface after 1, 2, 4 and 8 revolutions,
# the particle moves, and the new run's pile counts; then one wobbling run
# (refused by main) with its axial centroid.
#   tests/bench/drum3d/vee_ab.sh REF_TUMBLER [NEW_TUMBLER=build/tumbler]
set -euo pipefail
ref=$1
new=${2:-build/tumbler}
src=$(cd "$(dirname "$0")/../../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$src/schema/examples/drum3d-v-blender.json" "$tmp/example.json"
for f in 0.3 0.5 0.7; do
  printf '{"engine":"drum3d","container":{"shape":"v_blender","radius":0.05,"length":0.25,"angle":75},"fill":{"mass_fraction":%s},"rotation":{"revolutions":8},"material":{"axial_step":0.005},"initial":{"layout":"side_by_side"},"resolution":{"particles":100000,"slices":16},"outputs":["interface"],"seed":1}' "$f" >"$tmp/f$f.json"
done
printf '{"engine":"drum3d","container":{"shape":"v_blender","radius":0.05,"length":0.25,"angle":75},"fill":{"mass_fraction":0.3},"rotation":{"revolutions":8,"wobble":{"ratio":0.5}},"material":{"axial_step":0.005},"initial":{"layout":"axial_halves"},"resolution":{"particles":100000,"slices":16},"outputs":["centroid","axial_diffusivity"],"seed":1}' >"$tmp/wobble.json"
printf '{"engine":"drum3d","container":{"shape":"v_blender","radius":0.05,"length":0.25,"angle":75},"fill":{"mass_fraction":0.3},"rotation":{"revolutions":8},"material":{"axial_step":0.005},"initial":{"layout":"axial_halves"},"resolution":{"particles":100000,"slices":16},"outputs":["centroid","axial_diffusivity"],"seed":1}' >"$tmp/nowobble.json"
uptime
for f in "$tmp"/example.json "$tmp"/f*.json "$tmp"/nowobble.json "$tmp"/wobble.json; do
  b=$(basename "$f" .json)
  /usr/bin/time -f %U -o "$f.rt" nice "$ref" run "$f" >"$f.ref" 2>"$f.rerr" || true
  /usr/bin/time -f %U -o "$f.nt" nice "$new" run "$f" >"$f.new" 2>"$f.nerr" || true
  python3 - "$b" "$f.ref" "$f.new" "$f.rt" "$f.nt" <<'PY'
import json, sys
name, rf, nf, rt, nt = sys.argv[1:]
def load(p):
    try: return json.load(open(p))
    except Exception: return None
r, n = load(rf), load(nf)
def iface(d):
    if not d or 'series' not in d or 'interface' not in d['series']: return '-'
    pts = {round(p[0]): p[1] for p in d['series']['interface']['points']}
    return ' '.join('%.3f' % pts[k] if k in pts else '-' for k in (1, 2, 4, 8))
def summ(d, k):
    if not d: return 'refused'
    v = d.get('summary', {}).get(k)
    return '-' if v is None else ('%.4g' % v)
def cost(d, k): return '%.3g' % d['cost'][k] if d and 'cost' in d else '-'
cpu = lambda p: open(p).read().strip().splitlines()[-1]
print(f"{name}: interface at 1/2/4/8 rev  main [{iface(r)}]  new [{iface(n)}]")
print(f"   centroid_final main {summ(r,'centroid_final')} new {summ(n,'centroid_final')};"
      f" D_fit/D_step main {summ(r,'axial_diffusivity_ratio')} new {summ(n,'axial_diffusivity_ratio')};"
      f" wedge_fraction main {summ(r,'wedge_fraction')} new {summ(n,'wedge_fraction')}")
print(f"   moves main {cost(r,'moves')} new {cost(n,'moves')}; placement_failures new {cost(n,'placement_failures')};"
      f" cpu s main {cpu(rt)} new {cpu(nt)}")
if n and 'piles' in n.get('summary', {}): print('   piles', json.dumps(n['summary']['piles']))
if not r: print('   main:', open(rf.replace('.ref', '.rerr')).read().strip()[:200])
PY
done

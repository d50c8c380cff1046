#!/bin/bash
# drum3d containers other than the V-blender give exactly the results they
# gave before the V-blender's two-pile model (issue #10): runs the drum3d
# examples except the V-blender, and small variants of every other shape
# (outputs, layouts, wobbling, delta spread, direction), through a reference
# `tumbler` and this one; compares the result documents without `cost`
# (timings) and every artifact (PNG) byte for byte.
#   tests/bench/drum3d/same.sh REF_TUMBLER [NEW_TUMBLER=build/tumbler]
# REF_TUMBLER: main's binary (/work/benchbin/tumbler on the project machine).
set -euo pipefail
ref=$1
new=${2:-build/tumbler}
src=$(cd "$(dirname "$0")/../../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for f in "$src"/schema/examples/drum3d-*.json; do
  case $f in *v-blender*) continue ;; esac
  cp "$f" "$tmp/$(basename "$f")"
done
n=0
for shape in '{"shape":"cylinder","radius":0.05,"length":0.2}' \
             '{"shape":"double_cone","radius":0.05,"end_radius":0.01,"length":0.2}' \
             '{"shape":"sphere","radius":0.05}' \
             '{"shape":"regular_polygon","sides":5,"radius":0.05,"length":0.2}'; do
  for v in '"initial":{"layout":"axial_halves"},"outputs":["centroid","axial_variance","axial_diffusivity","profiles"]' \
           '"initial":{"layout":"top_bottom"},"rotation":{"revolutions":3,"direction":"ccw","wobble":{"ratio":0.5}},"outputs":["interface","snapshots"],"snapshots":{"revolutions":[1,3],"pixels":64}' \
           '"material":{"delta_spread":2,"axial_step":0.01},"fill":{"mass_fraction":0.45},"outputs":["centroid","profiles"]'; do
    n=$((n + 1))
    printf '{"engine":"drum3d","container":%s,"rotation":{"revolutions":3},%s,"resolution":{"particles":20000,"slices":16},"seed":%d}\n' \
      "$shape" "$v" "$n" | python3 -c "
import json,sys
# later keys win: merge the variant's rotation into the base's
t=sys.stdin.read(); pairs=json.loads(t, object_pairs_hook=lambda p: p)
def merge(p):
    d={}
    for k,v in p:
        v=merge(v) if isinstance(v,list) and v and isinstance(v[0],tuple) else v
        if isinstance(v,dict) and isinstance(d.get(k),dict): d[k].update(v)
        else: d[k]=v
    return d
print(json.dumps(merge(pairs)))" >"$tmp/variant-$n.json"
  done
done
strip() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d.pop('cost',None); print(json.dumps(d,sort_keys=True))" "$1"; }
same=0 differ=0 arts=0
for f in "$tmp"/*.json; do
  mkdir -p "$f.ra" "$f.na"
  nice "$ref" run "$f" --artifacts "$f.ra" >"$f.ref" 2>/dev/null
  nice "$new" run "$f" --artifacts "$f.na" >"$f.new" 2>/dev/null
  if ! grep -q '"summary"' "$f.new"; then
    differ=$((differ + 1))
    echo "NO RESULT: $(basename "$f")"
  elif cmp -s <(strip "$f.ref") <(strip "$f.new") && diff -r -q "$f.ra" "$f.na" >/dev/null; then
    same=$((same + 1))
    arts=$((arts + $(ls "$f.na" | wc -l)))
  else
    differ=$((differ + 1))
    echo "DIFFER: $(basename "$f")"
  fi
done
echo "drum3d scenes identical (document outside cost, and $arts artifacts): $same, different: $differ"
[ "$differ" -eq 0 ]

#!/bin/bash
# Convex containers give exactly the results they gave before the non-convex
# work (issue 10): runs the geometric examples and the paper's Table 1 shapes
# (circle, square, triangle, hexagon; fills 0.3, 0.5, 0.7, with the efficiency
# fit and the core) through a reference `tumbler` and this one and compares
# the result documents byte for byte without `cost` (timings).
#   tests/bench/nonconvex/convex_same.sh REF_TUMBLER [NEW_TUMBLER=build/tumbler]
# A reference binary: git archive <commit> | tar -x -C /tmp/ref; cmake and
# build its `tumbler` target.
set -euo pipefail
ref=$1
new=${2:-build/tumbler}
src=$(cd "$(dirname "$0")/../../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
n=0
for f in "$src"/schema/examples/geometric-*.json; do cp "$f" "$tmp/$(basename "$f")"; done
for shape in '{"shape":"circle","radius":0.1}' '{"shape":"regular_polygon","sides":4,"radius":0.1}' \
             '{"shape":"regular_polygon","sides":3,"radius":0.1}' '{"shape":"regular_polygon","sides":6,"radius":0.1}'; do
  for fill in 0.3 0.5 0.7; do
    n=$((n + 1))
    printf '{"engine":"geometric","container":%s,"fill":{"mass_fraction":%s},"rotation":{"revolutions":12},"material":{"delta":8,"delta_spread":2},"resolution":{"cells":120},"outputs":["efficiency","core"],"seed":%d}' \
      "$shape" "$fill" "$n" >"$tmp/table1-$n.json"
  done
done
strip() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d.pop('cost',None); print(json.dumps(d,sort_keys=True))" "$1"; }
same=0 differ=0
for f in "$tmp"/*.json; do
  nice "$ref" run "$f" >"$f.ref" 2>/dev/null
  nice "$new" run "$f" >"$f.new" 2>/dev/null
  if cmp -s <(strip "$f.ref") <(strip "$f.new"); then same=$((same + 1)); else differ=$((differ + 1)); echo "DIFFER: $(basename "$f")"; fi
done
echo "convex scenes identical: $same, different: $differ"
[ "$differ" -eq 0 ]

#!/bin/bash
# The geometric step in a non-convex container against a convex one with the
# same inside cells (issue 10: at most 3x), counted in instructions (callgrind,
# inside the avalanche kernels, see NC_COUNT below), so the ratio does
# not depend on the machine's load. The convex reference is a plain circle
# whose resolution gives the same inside cell count (pi/4 res^2), run in the
# same invocation. Scenes as bench_geo_nonconvex: mass fraction 0.6, delta
# 8 +- 2 deg, seed 1.
#   tests/bench/nonconvex/cost.sh [build=build] [cells=160] [revolutions=8]
# NC_COUNT=avalanche (default) counts only the avalanche kernels
# (geo_nc_avalanche, geo_grid_avalanche); NC_COUNT=step the whole geo_step as
# before, which includes the one-off grid build (a polygon outline's
# point-in-polygon tests were about 14 instructions per cell per avalanche at
# 8 revolutions, half the count). TUMBLER=path measures another binary.
set -euo pipefail
build=${1:-build}
cells=${2:-160}
revs=${3:-8}
bin=${TUMBLER:-$build/tumbler}
count=${NC_COUNT:-avalanche}
if [ "$count" = step ]; then toggles=(--toggle-collect=geo_step)
else toggles=(--toggle-collect=geo_nc_avalanche --toggle-collect=geo_grid_avalanche); fi
command -v valgrind >/dev/null || { echo "needs valgrind"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
B='{"shape":"circle","radius":0.1'
cases=(
  "out3|$B,\"baffles\":{\"count\":3,\"depth\":0.25,\"width\":0.2}}|cw"
  "out4|$B,\"baffles\":{\"count\":4,\"depth\":0.25,\"width\":0.2}}|cw"
  "out5|$B,\"baffles\":{\"count\":5,\"depth\":0.25,\"width\":0.2}}|cw"
  "out6|$B,\"baffles\":{\"count\":6,\"depth\":0.25,\"width\":0.2}}|cw"
  "in4|$B,\"baffles\":{\"count\":4,\"depth\":0.25,\"width\":0.1,\"direction\":\"in\"}}|cw"
  "in3|$B,\"baffles\":{\"count\":3,\"depth\":0.25,\"width\":0.1,\"direction\":\"in\"}}|cw"
  "nonuni3|$B,\"baffles\":{\"count\":3,\"depth\":0.25,\"width\":0.2,\"angles\":[90,180,300]}}|cw"
  "star_cw|{\"shape\":\"bent_star\",\"radius\":0.1,\"arms\":5,\"inner_radius\":0.06,\"bend\":30}|cw"
  "star_ccw|{\"shape\":\"bent_star\",\"radius\":0.1,\"arms\":5,\"inner_radius\":0.06,\"bend\":30}|ccw"
)
scene() { # container dir cells
  printf '{"engine":"geometric","container":%s,"fill":{"mass_fraction":0.6},"rotation":{"revolutions":%s,"direction":"%s"},"material":{"delta":8,"delta_spread":2},"resolution":{"cells":%s},"outputs":["core"],"seed":1}' "$1" "$revs" "$2" "$3"
}
# prints: instructions in geo_step, inside cells, avalanches
measure() { # name container dir cells
  scene "$2" "$3" "$4" >"$tmp/$1.json"
  nice -n 10 valgrind --tool=callgrind "${toggles[@]}" \
    --callgrind-out-file="$tmp/$1.cg" "$bin" run "$tmp/$1.json" >"$tmp/$1.out" 2>"$tmp/$1.err"
  local ir
  ir=$(grep -E '^summary:|^totals:' "$tmp/$1.cg" | head -1 | awk '{print $2}')
  python3 -c "import json,sys; d=json.load(open('$tmp/$1.out')); print($ir, d['cost']['cells'], d['cost']['steps'])"
}
uptime
echo "binary $bin, counting: $count"
printf '%-9s %7s %10s %7s %10s %8s\n' case cells instr/av/c res_c circ_i/a/c x_conv
worst=0
for c in "${cases[@]}"; do
  IFS='|' read -r name cont dir <<<"$c"
  read -r ir inside steps < <(measure "$name" "$cont" "$dir" "$cells")
  res_c=$(python3 -c "import math; print(round(math.sqrt($inside/(math.pi/4))))")
  read -r irc insidec stepsc < <(measure "circ_$name" "$B}" cw "$res_c")
  python3 -c "
a=$ir/$steps/$inside; b=$irc/$stepsc/$insidec
print('%-9s %7d %10.2f %7d %10.2f %8.2f' % ('$name', $inside, a, $res_c, b, a/b))"
done | tee "$tmp/table"
awk 'NR>0 {if ($6+0 > m) m = $6+0} END {printf "worst ratio %.2f (target <= 3)\n", m}' "$tmp/table"

#!/usr/bin/env bash
# Particle-steps per second of the dem engine against LAMMPS and LIGGGHTS on the
# reference drum of /work/shared/peers, side by side in one invocation (the
# machine is shared: compare ratios from the same run). Each peer's run.sh
# installs and measures its peer; Tumbler runs the same scene (drum-lammps.json:
# 9,855 lattice spheres, drum-liggghts.json: 8,000 poured spheres; r = 1 mm,
# rho 2500, Y 1e7, nu 0.3, e 0.5, mu 0.5, dt 2e-5 s, skin 0.5 mm, fixed end
# walls, 10 rpm) and times the same 5,000 rotating steps after settling.
#   tests/bench/dem/run.sh [build-dir] [reps]
# Prints one line per measurement and a Markdown table. Besides the wall-clock
# rates it prints CPU-share-corrected ones (rate x wall / CPU seconds of the
# process: for a peer over its whole run.sh, for Tumbler over the timed phase),
# because other jobs on the machine take an unknown share of the cores.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(realpath "${1:-build}")
reps=${2:-1}
peers=${PEERS:-/work/shared/peers}
run=$build/tests/bench/dem/dem_run
[ -x "$run" ] || { echo "build dem_run first: cmake --build $build --target dem_run" >&2; exit 2; }
out=$(mktemp -d /tmp/tumbler-dem-bench-XXXXXX)
trap 'rm -rf "$out"' EXIT

peer() { # name script args...: prints "rate corrected"
  local name=$1 script=$2; shift 2
  local t0 line rate wall cpu
  /usr/bin/time -f "%e %U %S" -o "$out/time" bash "$script" "$@" > "$out/peer.txt" 2>&1 || true
  line=$(grep particle_steps_per_s "$out/peer.txt" | tail -1)
  rate=$(echo "$line" | sed -E 's/.*particle_steps_per_s=([0-9.e+]+).*/\1/')
  read -r wall user sys < "$out/time"
  python3 -c "r=$rate; w=$wall; c=$user+$sys; print(f'{r:.4g} {r*w/c:.4g} {c/w:.2f}')"
}

tumbler() { # scene threads: prints "rate corrected cpu_share"
  OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} "$run" "$1" "$2" > "$out/t.json"
  python3 - "$out/t.json" <<'EOF'
import json, sys
c = json.load(open(sys.argv[1]))["cost"]
ps = c["rotation_steps"] * c["particles"]
w, u = c["rotation_seconds"], c["rotation_cpu_seconds"]
print(f"{ps / w:.4g} {ps / u:.4g} {u / w:.2f}")
EOF
}

echo "# dem bench: $(date -u +%FT%TZ), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
rows=()
for r in $(seq 1 "$reps"); do
  read -r lr lc lu < <(peer lammps "$peers/lammps-drum/run.sh" 5000 10000)
  echo "lammps   rep $r: $lr particle-steps/s (cpu share $lu, corrected $lc)"
  read -r t1r t1c t1u < <(tumbler "$here/drum-lammps.json" 1)
  echo "tumbler  rep $r, lammps scene, 1 thread: $t1r (cpu share $t1u, corrected $t1c)"
  read -r t2r t2c t2u < <(tumbler "$here/drum-lammps.json" 2)
  echo "tumbler  rep $r, lammps scene, 2 threads: $t2r (cpu share $t2u)"
  read -r gr gc gu < <(peer liggghts "$peers/liggghts-drum/run.sh" 8000 5000 20000)
  echo "liggghts rep $r: $gr particle-steps/s (cpu share $gu, corrected $gc)"
  read -r u1r u1c u1u < <(tumbler "$here/drum-liggghts.json" 1)
  echo "tumbler  rep $r, liggghts scene, 1 thread: $u1r (cpu share $u1u, corrected $u1c)"
  read -r u2r u2c u2u < <(tumbler "$here/drum-liggghts.json" 2)
  echo "tumbler  rep $r, liggghts scene, 2 threads: $u2r (cpu share $u2u)"
  rows+=("| $r | $lr | $t1r | $(python3 -c "print(f'{$t1r/$lr:.2f}')") | $(python3 -c "print(f'{$t1c/$lc:.2f}')") | $gr | $u1r | $(python3 -c "print(f'{$u1r/$gr:.2f}')") | $(python3 -c "print(f'{$u1c/$gc:.2f}')") | $t2r | $(python3 -c "print(f'{$t2r/$t1r:.2f}')") ($t2u) | $u2r | $(python3 -c "print(f'{$u2r/$u1r:.2f}')") ($u2u) |")
done
echo
echo "| rep | LAMMPS | Tumbler (LAMMPS scene) | ratio | ratio, CPU-corrected | LIGGGHTS | Tumbler (LIGGGHTS scene) | ratio | ratio, CPU-corrected | Tumbler 2 threads (LAMMPS scene) | 2 threads / 1 (CPU share) | Tumbler 2 threads (LIGGGHTS scene) | 2 threads / 1 (CPU share) |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"

#!/bin/bash
# Slurm job array: one task per scene file of a directory, each
# `tumbler run SCENE > SCENE.result.json`.
# Usage: n=$(ls scenes/*.json | wc -l); sbatch --array=0-$((n-1)) deploy/slurm/tumbler-sweep.sbatch scenes
#SBATCH --job-name=tumbler-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=tumbler-%A_%a.out
#SBATCH --error=tumbler-%A_%a.err
set -euo pipefail

dir=${1:?usage: sbatch --array=0-N tumbler-sweep.sbatch DIR}
tumbler=${TUMBLER:-tumbler}
mapfile -t scenes < <(find "$dir" -maxdepth 1 -name '*.json' ! -name '*.result.json' | sort)
scene=${scenes[${SLURM_ARRAY_TASK_ID:?run as a job array}]}
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
tmp="${scene%.json}.result.json.partial.$$"
"$tumbler" run "$scene" >"$tmp"
mv "$tmp" "${scene%.json}.result.json"

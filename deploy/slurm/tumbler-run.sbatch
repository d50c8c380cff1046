#!/bin/bash
# Slurm batch script: one scene, one node, `tumbler run SCENE > RESULT`.
# Usage: sbatch deploy/slurm/tumbler-run.sbatch scene.json [result.json]
# The result JSON is the same document GET /jobs/{id}/results serves (same
# code path); artifacts (PNG snapshots) go to ${RESULT%.json}-artifacts/.
# An invalid scene exits 2 with a problem+json document in the .err file.
#SBATCH --job-name=tumbler
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=4
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=tumbler-%j.out
#SBATCH --error=tumbler-%j.err
set -euo pipefail

scene=${1:?usage: sbatch tumbler-run.sbatch scene.json [result.json]}
result=${2:-${scene%.json}.result.json}
tumbler=${TUMBLER:-tumbler}

# The engines use OpenMP inside a run; give them the CPUs Slurm granted.
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
export OMP_PROC_BIND=close

artifacts="${result%.json}-artifacts"
mkdir -p "$artifacts"
# Write to a temporary file first so a failed run never leaves a truncated
# result that looks complete.
tmp="$result.partial.$$"
"$tumbler" run --artifacts "$artifacts" "$scene" >"$tmp"
mv "$tmp" "$result"
echo "tumbler: $scene -> $result ($(wc -c <"$result") bytes)"

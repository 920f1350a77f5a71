#!/bin/bash
# Submits a sweep to Slurm: a job array of SHARDS tasks (sweep.sbatch) and a
# merge job (merge.sbatch) that runs when every task has succeeded. Prints the
# two job ids. With SBATCH_HOLD=1 the array is submitted held (released with
# `scontrol release ID`).
#
#   deploy/slurm/submit.sh OUT SHARDS WORLD [SWEEP ARGUMENTS...]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=$1 shards=$2
mkdir -p "$out/logs"
hold=()
if [ -n "${SBATCH_HOLD:-}" ]; then hold=(--hold); fi
array=$(sbatch --parsable "${hold[@]}" --array=0-$((shards - 1)) \
  --output="$out/logs/sweep_%A_%a.out" "$here/sweep.sbatch" "$@")
merge=$(sbatch --parsable --dependency=afterok:"$array" \
  --output="$out/logs/merge_%j.out" "$here/merge.sbatch" "$out" "$shards")
echo "$array $merge"

#!/bin/bash
# One shard of a cobot sweep, as one task of a Slurm job array (docs/scale.md):
#
#   sbatch --array=0-$((SHARDS - 1)) sweep.sbatch OUT SHARDS WORLD [SWEEP ARGUMENTS...]
#
# Task K writes OUT/shard_K.csv (OUT/shard_K.csv.partial with the cases it
# finished, if it fails). COBOT names the binary (default: `cobot` on PATH).
#SBATCH --job-name=cobot-sweep
#SBATCH --cpus-per-task=1
set -euo pipefail
out=$1 shards=$2 world=$3
shift 3
"${COBOT:-cobot}" sweep "$world" "$@" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet \
  --shard "$SLURM_ARRAY_TASK_ID/$shards" \
  --csv "$out/shard_$SLURM_ARRAY_TASK_ID.csv"

#!/bin/bash
# Merges a sweep's shards into OUT/sweep.csv, byte for byte what one machine
# writes; submitted to run once every task of the array has succeeded:
#
#   sbatch --dependency=afterok:ARRAY_JOB merge.sbatch OUT SHARDS
#
# Every shard is named, so that a missing one is reported by its index.
#SBATCH --job-name=cobot-merge
set -euo pipefail
out=$1 shards=$2
files=()
for ((k = 0; k < shards; k++)); do
  files+=("$out/shard_$k.csv")
done
"${COBOT:-cobot}" merge "$out/sweep.csv" "${files[@]}"

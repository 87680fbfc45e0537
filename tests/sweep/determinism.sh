#!/usr/bin/env bash
# The same config and seed give a byte-identical results.csv for 1 and 2 threads, batch sizes 1, 3
# and 8, and for 3 shards (as a Slurm job array would run them) merged with `hybridlearn merge`.
# Usage: determinism.sh HYBRIDLEARN CONFIG WORKDIR
set -euo pipefail
hl=$1 cfg=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
"$hl" sweep "$cfg" --out "$work/ref" --threads 1 --batch 8 --quiet >/dev/null
for tb in "2 8" "1 1" "2 3" "2 1"; do
  set -- $tb
  "$hl" sweep "$cfg" --out "$work/t$1-b$2" --threads "$1" --batch "$2" --quiet >/dev/null
  cmp "$work/ref/results.csv" "$work/t$1-b$2/results.csv"
  echo "threads $1, batch $2: identical"
done
for i in 1 2 3; do  # a job array --array=1-3: IDs 1..3, minimum 1
  SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_COUNT=3 \
    "$hl" sweep "$cfg" --out "$work/array" --threads 1 --quiet >/dev/null
done
ls -d "$work"/array/shard-{0,1,2}-of-3 >/dev/null
"$hl" merge "$work/array" >/dev/null
cmp "$work/ref/results.csv" "$work/array/results.csv"
echo "3 Slurm-array shards merged: identical"

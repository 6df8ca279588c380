#!/usr/bin/env bash
# One task of a SLURM job array that generates a dataset in shards, or (MERGE=1) the merge
# of the shards. Submit both with examples/deploy/slurm-submit.sh, which makes the merge
# depend on every shard (--dependency=afterok): the merge never starts early, never polls.
#
# Settings come from the environment of the submission (sbatch --export=ALL passes it on):
#   SCENES (10000)  SEED (1)  SHARDS (16, the array is 0..SHARDS-1)  OUT ($PWD/dataset)
#   ISOLATE (isolate: the binary)  ADAPTER (auto; software = Mesa lavapipe, no GPU needed)
#   DATASET_ARGS (more `isolate dataset` arguments, the same for every shard and the merge
#   check, e.g. "--split 0.8,0.1,0.1 --amodal")
#
# Every shard writes its own folder, OUT/shard-K; a shard that is preempted, cancelled or
# fails is resumed by resubmitting its array index (finished samples are verified and
# kept). The merged dataset, OUT/merged, is byte for byte what one unsharded run writes.
#SBATCH --job-name=isolate-dataset
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=isolate-dataset-%A-%a.log
set -euo pipefail

SCENES=${SCENES:-10000}
SEED=${SEED:-1}
SHARDS=${SHARDS:-16}
OUT=${OUT:-$PWD/dataset}
ISOLATE=${ISOLATE:-isolate}
read -r -a extra <<<"${DATASET_ARGS:-}"

if [ "${MERGE:-0}" = 1 ]; then
  shards=()
  for k in $(seq 0 $((SHARDS - 1))); do shards+=("$OUT/shard-$k"); done
  # A merge that ran before (a restarted job) finds its own output, verifies it and exits 0.
  exec "$ISOLATE" dataset merge "${shards[@]}" --out "$OUT/merged"
fi

K=${SLURM_ARRAY_TASK_ID:?run this as a job array: examples/deploy/slurm-submit.sh}
exec "$ISOLATE" dataset --scenes "$SCENES" --seed "$SEED" --shard "$K/$SHARDS" \
  --out "$OUT/shard-$K" --adapter "${ADAPTER:-auto}" "${extra[@]}"

#!/usr/bin/env bash
# A SLURM job array that generates one dataset in shards, then merges them.
#
#   sbatch --array=0-15 examples/deploy/slurm-array.sh        # 16 shards
#   sbatch --dependency=afterok:<array job id> --export=MERGE=1 examples/deploy/slurm-array.sh
#
# Every shard writes its own folder; a shard that is preempted or fails is resumed by
# resubmitting the same array index (finished samples are skipped). The merged dataset is
# byte for byte what one unsharded run would have written.
#SBATCH --job-name=isolate-dataset
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=isolate-dataset-%A-%a.log
set -euo pipefail

SCENES=${SCENES:-10000}
SEED=${SEED:-1}
SHARDS=${SHARDS:-16}              # must match --array=0-(SHARDS-1)
OUT=${OUT:-$PWD/dataset}
ISOLATE=${ISOLATE:-isolate}       # the binary: cargo build --release, then target/release/isolate

if [ "${MERGE:-0}" = 1 ]; then
  shards=()
  for k in $(seq 0 $((SHARDS - 1))); do shards+=("$OUT/shard-$k"); done
  exec "$ISOLATE" dataset merge "${shards[@]}" --out "$OUT/merged"
fi

K=${SLURM_ARRAY_TASK_ID:?run this as a job array (sbatch --array=0-$((SHARDS - 1)))}
# No GPU on the node? --adapter software uses Mesa lavapipe (apt-get install mesa-vulkan-drivers).
exec "$ISOLATE" dataset --scenes "$SCENES" --seed "$SEED" --shard "$K/$SHARDS" \
  --out "$OUT/shard-$K" --adapter "${ADAPTER:-auto}"

#!/usr/bin/env bash
# One task of a SLURM job array that generates a dataset in shards, or (MERGE=1) the merge
# of the shards. Submit both with examples/deploy/slurm-submit.sh, which makes the merge
# depend on every shard (--dependency=afterok): the merge never starts early. A resubmitted
# merge (ARRAY=k) depends on task k only, so the merge also waits until every shard folder
# holds its manifest.json before it merges.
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
# Every number is refused unless it is plain decimal digits within its range, before any
# arithmetic sees it: bash's $(( )) would run a command hidden in "a[$(cmd)]" and read "010"
# as octal. (The same checks are in slurm-submit.sh: SLURM runs a copy of this script from
# its spool folder, where no file beside it can be sourced.)

refuse() {
  echo "$(basename "$0"): $1 (nothing was submitted or run)" >&2
  exit 2
}

# whole NAME VALUE MIN MAX
whole() {
  if ! [[ $2 =~ ^(0|[1-9][0-9]{0,8})$ ]]; then
    refuse "$1=$2 is not a whole number (decimal digits, no leading zero, at most 9)"
  fi
  if [ "$2" -lt "$3" ] || [ "$2" -gt "$4" ]; then
    refuse "$1=$2: from $3 to $4"
  fi
}

SCENES=${SCENES:-10000}
SEED=${SEED:-1}
SHARDS=${SHARDS:-16}
OUT=${OUT:-$PWD/dataset}
ISOLATE=${ISOLATE:-isolate}
MERGE=${MERGE:-0}
whole SCENES "$SCENES" 1 1000000
whole SHARDS "$SHARDS" 1 100000
[ "$SHARDS" -le "$SCENES" ] || refuse "SHARDS=$SHARDS: more shards than the SCENES=$SCENES samples"
[[ $SEED =~ ^(0|[1-9][0-9]{0,18})$ ]] || refuse "SEED=$SEED is not a whole number"
[[ $MERGE =~ ^[01]$ ]] || refuse "MERGE=$MERGE: 0 or 1"
read -r -a extra <<<"${DATASET_ARGS:-}"

if [ "$MERGE" = 1 ] && [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  refuse "MERGE=1 in task $SLURM_ARRAY_TASK_ID of a job array: the merge is a job of its own (slurm-submit.sh submits it)"
fi
if [ "$MERGE" = 1 ]; then
  shards=()
  for k in $(seq 0 $((SHARDS - 1))); do shards+=("$OUT/shard-$k"); done
  # A resubmitted merge depends on the resubmitted tasks only: wait until every shard
  # folder holds its manifest.json (each shard writes it last, once complete), checking
  # every MERGE_POLL_S seconds (30), for at most MERGE_WAIT_S (the job's time limit ends
  # it first).
  poll=${MERGE_POLL_S:-30}
  whole MERGE_POLL_S "$poll" 1 3600
  wait_s=${MERGE_WAIT_S:-86400}
  whole MERGE_WAIT_S "$wait_s" 0 10000000
  waited=0
  for s in "${shards[@]}"; do
    while ! [ -f "$s/manifest.json" ]; do
      if [ "$waited" -ge "$wait_s" ]; then
        echo "slurm-array.sh: $s is still not finished after ${waited} s; resubmit its index" >&2
        exit 1
      fi
      echo "waiting for $s (no manifest.json yet)"
      sleep "$poll"
      waited=$((waited + poll))
    done
  done
  # A merge that ran before (a restarted job) finds its own output, verifies it and exits 0.
  exec "$ISOLATE" dataset merge "${shards[@]}" --out "$OUT/merged"
fi

K=${SLURM_ARRAY_TASK_ID:?run this as a job array: examples/deploy/slurm-submit.sh}
whole SLURM_ARRAY_TASK_ID "$K" 0 $((SHARDS - 1))
exec "$ISOLATE" dataset --scenes "$SCENES" --seed "$SEED" --shard "$K/$SHARDS" \
  --out "$OUT/shard-$K" --adapter "${ADAPTER:-auto}" "${extra[@]}"

#!/usr/bin/env bash
# Submits a sharded dataset to SLURM: the shard tasks as one job array, then the merge as a
# job that depends on all of them (afterok), so that it starts only once every shard has
# finished, and is cancelled, not left waiting, if one fails (--kill-on-invalid-dep).
#
#   SCENES=10000 SHARDS=16 OUT=/shared/dataset ISOLATE=/opt/isolate/bin/isolate \
#     examples/deploy/slurm-submit.sh
#   ARRAY=3,7 examples/deploy/slurm-submit.sh     # after shards 3 and 7 failed or were
#                                                 # cancelled: resubmit them (they resume),
#                                                 # and a new merge after them
#
# A resubmitted merge depends on the resubmitted tasks only, so it also waits, before it
# merges, until every shard folder holds its manifest.json (shards of the first submission
# may still be running or pending; see slurm-array.sh).
#
# Settings: those of slurm-array.sh (SCENES, SEED, SHARDS, OUT, ISOLATE, ADAPTER,
# DATASET_ARGS), taken from this environment and passed on with --export=ALL; ARRAY (the
# indices to submit, default 0-(SHARDS-1): numbers, ranges A-B and commas, each below
# SHARDS); SBATCH_OPTS (more sbatch options for both jobs, e.g. "--partition=gpu
# --gres=gpu:1"). Every number is checked before it is used. Prints the two job ids.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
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
SHARDS=${SHARDS:-16}
whole SHARDS "$SHARDS" 1 100000
ARRAY=${ARRAY:-0-$((SHARDS - 1))}
if ! [[ $ARRAY =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]]; then
  refuse "ARRAY=$ARRAY: give indices, ranges and commas such as 3,7 or 0-15"
fi
IFS=, read -r -a ranges <<<"$ARRAY"
for r in "${ranges[@]}"; do
  for k in ${r/-/ }; do
    whole "an index of ARRAY" "$k" 0 $((SHARDS - 1))
  done
done
read -r -a opts <<<"${SBATCH_OPTS:-}"
export SHARDS

array=$(sbatch --parsable --array="$ARRAY" --export=ALL "${opts[@]}" "$here/slurm-array.sh")
array=${array%%;*}
merge=$(sbatch --parsable --job-name=isolate-dataset-merge --dependency="afterok:$array" \
  --kill-on-invalid-dep=yes --output=isolate-dataset-merge-%j.log \
  --export=ALL,MERGE=1 "${opts[@]}" "$here/slurm-array.sh")
merge=${merge%%;*}
echo "shards: job array $array (indices $ARRAY)"
echo "merge: job $merge (after every shard of $array has succeeded, and every shard folder is complete)"

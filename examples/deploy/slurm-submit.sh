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
# --gres=gpu:1"). Every setting is checked here, before anything is submitted, as the tasks
# check it again. Prints the two job ids.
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
# Everything the tasks will check, checked here first: a bad value is refused before the
# array is submitted, not by every task of it.
SCENES=${SCENES:-10000}
SEED=${SEED:-1}
SHARDS=${SHARDS:-16}
whole SCENES "$SCENES" 1 1000000
whole SHARDS "$SHARDS" 1 100000
[ "$SHARDS" -le "$SCENES" ] || refuse "SHARDS=$SHARDS: more shards than the SCENES=$SCENES samples"
[[ $SEED =~ ^(0|[1-9][0-9]{0,18})$ ]] || refuse "SEED=$SEED is not a whole number"
whole MERGE_POLL_S "${MERGE_POLL_S:-30}" 1 3600
whole MERGE_WAIT_S "${MERGE_WAIT_S:-86400}" 0 10000000
case ${ADAPTER:-auto} in
  auto | gpu | software) ;;
  *) refuse "ADAPTER=$ADAPTER: auto, gpu or software" ;;
esac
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
export SCENES SEED SHARDS

# MERGE=0 for the shard tasks whatever this environment holds (an exported MERGE=1 would
# make every task a merge waiting for shards that are never made).
array=$(sbatch --parsable --array="$ARRAY" --export=ALL,MERGE=0 "${opts[@]}" "$here/slurm-array.sh")
array=${array%%;*}
merge=$(sbatch --parsable --job-name=isolate-dataset-merge --dependency="afterok:$array" \
  --kill-on-invalid-dep=yes --output=isolate-dataset-merge-%j.log \
  --export=ALL,MERGE=1 "${opts[@]}" "$here/slurm-array.sh")
merge=${merge%%;*}
echo "shards: job array $array (indices $ARRAY)"
echo "merge: job $merge (after every shard of $array has succeeded, and every shard folder is complete)"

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
# Settings: those of slurm-array.sh (SCENES, SEED, SHARDS, OUT, ISOLATE, ADAPTER,
# DATASET_ARGS), taken from this environment and passed on with --export=ALL; ARRAY (the
# indices to submit, default 0-(SHARDS-1)); SBATCH_OPTS (more sbatch options for both
# jobs, e.g. "--partition=gpu --gres=gpu:1"). Prints the two job ids.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
SHARDS=${SHARDS:-16}
ARRAY=${ARRAY:-0-$((SHARDS - 1))}
read -r -a opts <<<"${SBATCH_OPTS:-}"
export SHARDS

array=$(sbatch --parsable --array="$ARRAY" --export=ALL "${opts[@]}" "$here/slurm-array.sh")
array=${array%%;*}
merge=$(sbatch --parsable --job-name=isolate-dataset-merge --dependency="afterok:$array" \
  --kill-on-invalid-dep=yes --output=isolate-dataset-merge-%j.log \
  --export=ALL,MERGE=1 "${opts[@]}" "$here/slurm-array.sh")
merge=${merge%%;*}
echo "shards: job array $array (indices $ARRAY)"
echo "merge: job $merge (after every shard of $array has succeeded)"

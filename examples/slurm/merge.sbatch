#!/usr/bin/env bash
# Merge the shard directories of a sharded microsurf run into one run directory.
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID --kill-on-invalid-dep=yes \
#          --export=ALL,N=$N,SHARDS=shards,OUT=run merge.sbatch
#
# afterok on an array job waits for every task to succeed; with --kill-on-invalid-dep=yes a
# failed shard cancels this job instead of leaving it pending forever. The result, OUT, is a
# normal run directory (run.json, table.csv, table.exr and the pictures), the same tables as a
# one-process `microsurf run` of the scene. submit.sh submits this with the array.
#
# Environment (all optional; relative paths are resolved against the job's directory):
#   MICROSURF  the microsurf binary                     (default: microsurf, from PATH)
#   SHARDS     the directory holding shard-0 ... shard-(N-1)  (default: microsurf-shards)
#   N          the number of shards: when set, exactly shard-0 ... shard-(N-1) are merged and a
#              missing one is an error; when unset, SHARDS is handed to merge as a directory
#              of shard directories
#   OUT        the run directory to write                     (default: microsurf-out)
#   NO_PLOTS   1 to skip the pictures (--no-plots)
#   THREADS    worker threads of the comparison        (default: SLURM_CPUS_PER_TASK if set)
#   MERGE_ARGS extra flags for `microsurf merge`, split on whitespace (e.g. "--force")
#
#SBATCH --job-name=microsurf-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=microsurf-merge-%j.out
set -euo pipefail

MICROSURF=${MICROSURF:-microsurf}
SHARDS=${SHARDS:-microsurf-shards}
N=${N:-}
OUT=${OUT:-microsurf-out}
NO_PLOTS=${NO_PLOTS:-0}
THREADS=${THREADS:-${SLURM_CPUS_PER_TASK:-}}
MERGE_ARGS=${MERGE_ARGS:-}

die() { echo "merge.sbatch: $*" >&2; exit 2; }

[[ -d $SHARDS ]] || die "shard directory $SHARDS not found (from $PWD)"

inputs=()
if [[ -n $N ]]; then
  [[ $N =~ ^[1-9][0-9]*$ ]] || die "shard count N=$N is not a positive integer"
  for ((k = 0; k < N; k++)); do
    [[ -d $SHARDS/shard-$k ]] || die "shard $k of $N is missing: $SHARDS/shard-$k"
    inputs+=("$SHARDS/shard-$k")
  done
else
  inputs=("$SHARDS")
fi

args=(merge "${inputs[@]}" --out "$OUT")
[[ $NO_PLOTS == 1 ]] && args+=(--no-plots)
[[ -n $THREADS ]] && args+=(--threads "$THREADS")
# shellcheck disable=SC2206 # MERGE_ARGS is split on whitespace on purpose
[[ -n $MERGE_ARGS ]] && args+=($MERGE_ARGS)

echo "microsurf merge of ${N:-all} shards in $SHARDS -> $OUT on $(hostname) (job ${SLURM_JOB_ID:-none})"
start=$SECONDS
"$MICROSURF" "${args[@]}"
echo "merge done in $((SECONDS - start)) s: $OUT"

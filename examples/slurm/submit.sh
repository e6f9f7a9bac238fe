#!/usr/bin/env bash
# Submit a sharded microsurf run to Slurm: a job array of N shards, then the merge, which runs
# only after every shard has succeeded.
#
#   examples/slurm/submit.sh SCENE.toml N [OUT]
#
# OUT (default microsurf-out) becomes a normal run directory. Shard directories go to
# $SHARDS/shard-K and job logs to $LOGS. Prints what it submitted on stderr and the two job ids,
# "ARRAY_JOB_ID MERGE_JOB_ID", on stdout:
#
#   read -r array merge < <(examples/slurm/submit.sh scene.toml 16 run)
#
# Environment (all optional):
#   MICROSURF     the microsurf binary on the compute nodes (default: microsurf, from PATH; a
#                 path is made absolute)
#   SHARDS        the shard directories' parent      (default: OUT-shards)
#   LOGS          the job logs' directory            (default: OUT-logs)
#   THREADS       worker threads per shard           (default: the task's --cpus-per-task)
#   CPUS_PER_TASK --cpus-per-task of each shard      (default: the script's, 1)
#   MAX_PARALLEL  run at most this many shards at once (--array=0-(N-1)%MAX_PARALLEL)
#   NO_PLOTS      1: the merged run has no pictures
#   SBATCH_ARGS        extra sbatch options for both jobs (e.g. "--partition=short --account=x")
#   ARRAY_SBATCH_ARGS  extra sbatch options for the array only (e.g. "--time=01:00:00")
#   MERGE_SBATCH_ARGS  extra sbatch options for the merge only
#   RUN_ARGS, MERGE_ARGS  extra microsurf flags, see array.sbatch and merge.sbatch
# The *_ARGS variables are split on whitespace. Every path must be visible from the compute
# nodes (a shared file system).
set -euo pipefail

usage() { echo "usage: $0 SCENE.toml N [OUT]" >&2; exit 2; }
die() { echo "submit.sh: $*" >&2; exit 2; }

[[ $# -ge 2 && $# -le 3 ]] || usage
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

SCENE=$(realpath -m -- "$1")
N=$2
OUT=$(realpath -m -- "${3:-microsurf-out}")
SHARDS=$(realpath -m -- "${SHARDS:-$OUT-shards}")
LOGS=$(realpath -m -- "${LOGS:-$OUT-logs}")
MICROSURF=${MICROSURF:-microsurf}
NO_PLOTS=${NO_PLOTS:-0}

[[ -f $SCENE ]] || die "scene file $1 not found"
[[ $N =~ ^[1-9][0-9]*$ ]] || die "N=$N is not a positive integer"
command -v sbatch >/dev/null || die "sbatch not found: load Slurm (module load slurm) or run this on a login node"
if [[ $MICROSURF == */* ]]; then
  MICROSURF=$(realpath -m -- "$MICROSURF")
  [[ -x $MICROSURF ]] || die "MICROSURF=$MICROSURF is not an executable"
fi
[[ $SHARDS != "$OUT" ]] || die "SHARDS and OUT must differ"

mkdir -p "$SHARDS" "$LOGS"
export MICROSURF SCENE N SHARDS OUT NO_PLOTS
[[ -n ${THREADS:-} ]] && export THREADS

array_range="0-$((N - 1))"
[[ -n ${MAX_PARALLEL:-} ]] && array_range+="%$MAX_PARALLEL"

# shellcheck disable=SC2206 # the *_ARGS are split on whitespace on purpose
common=(--parsable --export=ALL ${SBATCH_ARGS:-})
# shellcheck disable=SC2206
array_opts=(--array="$array_range" --output="$LOGS/shard-%A_%a.out" ${ARRAY_SBATCH_ARGS:-})
[[ -n ${CPUS_PER_TASK:-} ]] && array_opts+=(--cpus-per-task="$CPUS_PER_TASK")

array_id=$(sbatch "${common[@]}" "${array_opts[@]}" "$here/array.sbatch")
array_id=${array_id%%;*}   # --parsable prints "id" or "id;cluster"
[[ $array_id =~ ^[0-9]+$ ]] || die "sbatch did not return a job id for the array: $array_id"

# shellcheck disable=SC2206
merge_opts=(--dependency="afterok:$array_id" --kill-on-invalid-dep=yes
            --output="$LOGS/merge-%j.out" ${MERGE_SBATCH_ARGS:-})
if ! merge_id=$(sbatch "${common[@]}" "${merge_opts[@]}" "$here/merge.sbatch"); then
  scancel "$array_id" || true
  die "submitting the merge failed; cancelled the array job $array_id"
fi
merge_id=${merge_id%%;*}

echo "array job $array_id: $N shards of $SCENE into $SHARDS (logs in $LOGS)" >&2
echo "merge job $merge_id (afterok:$array_id): $OUT" >&2
echo "$array_id $merge_id"

#!/usr/bin/env bash
# One shard of a sharded microsurf run, as one task of a Slurm job array.
#
#   sbatch --array=0-$((N-1)) --export=ALL,N=$N,SCENE=scene.toml,SHARDS=shards array.sbatch
#
# Task K simulates shard K of N into $SHARDS/shard-K (a shard directory; merge.sbatch turns the
# shard directories into one run directory). submit.sh submits this and the merge together.
#
# Environment (all optional; paths are resolved against the directory the job runs in, the
# submit directory unless --chdir says otherwise, so prefer absolute paths):
#   MICROSURF  the microsurf binary                       (default: microsurf, from PATH)
#   SCENE      the scene file                             (default: scene.toml)
#   SHARDS     the directory that receives shard-K        (default: microsurf-shards)
#   N          the number of shards                       (default: SLURM_ARRAY_TASK_COUNT;
#              set it whenever the array is not exactly 0-(N-1), e.g. when resubmitting
#              failed tasks with --array=3,7)
#   K          the shard index                            (default: SLURM_ARRAY_TASK_ID)
#   THREADS    worker threads                             (default: SLURM_CPUS_PER_TASK if set,
#              else microsurf's default of all cores)
#   RUN_ARGS   extra flags for `microsurf run`, split on whitespace (e.g. "--force")
#
#SBATCH --job-name=microsurf-shard
#SBATCH --cpus-per-task=1
#SBATCH --output=microsurf-shard-%A_%a.out
set -euo pipefail

MICROSURF=${MICROSURF:-microsurf}
SCENE=${SCENE:-scene.toml}
SHARDS=${SHARDS:-microsurf-shards}
K=${K:-${SLURM_ARRAY_TASK_ID:-}}
N=${N:-${SLURM_ARRAY_TASK_COUNT:-}}
THREADS=${THREADS:-${SLURM_CPUS_PER_TASK:-}}
RUN_ARGS=${RUN_ARGS:-}

die() { echo "array.sbatch: $*" >&2; exit 2; }

[[ -n $K ]] || die "no shard index: run as a job array task (sbatch --array=0-\$((N-1))) or set K"
[[ -n $N ]] || die "no shard count: set N (or run as a job array task, which sets SLURM_ARRAY_TASK_COUNT)"
[[ $K =~ ^[0-9]+$ ]] || die "shard index K=$K is not a non-negative integer"
[[ $N =~ ^[1-9][0-9]*$ ]] || die "shard count N=$N is not a positive integer"
(( K < N )) || die "shard index $K is outside 0..$((N - 1)) (N=$N); with an array other than 0-(N-1), set N"
[[ -f $SCENE ]] || die "scene file $SCENE not found (from $PWD)"

mkdir -p "$SHARDS"

args=(run "$SCENE" --shard "$K/$N" --out "$SHARDS/shard-$K" --quiet)
[[ -n $THREADS ]] && args+=(--threads "$THREADS")
# shellcheck disable=SC2206 # RUN_ARGS is split on whitespace on purpose
[[ -n $RUN_ARGS ]] && args+=($RUN_ARGS)

echo "microsurf shard $K/$N of $SCENE -> $SHARDS/shard-$K on $(hostname) (job ${SLURM_JOB_ID:-none})"
start=$SECONDS
"$MICROSURF" "${args[@]}"
echo "shard $K/$N done in $((SECONDS - start)) s"

#!/usr/bin/env bash
# End-to-end test of the Slurm scripts in examples/slurm/: bring up a single-node Slurm cluster
# on the loopback interface, run a small scene as a 4-shard job array plus the dependent merge
# through examples/slurm/submit.sh, and check that the merged run directory equals a
# one-process `microsurf run` of the same scene (table.csv and table.exr byte for byte,
# run.json except its "timing" object).
#
#   bash tests/slurm/run.sh
#
# Needs root (it starts munged, slurmctld and slurmd) and, on Debian 12:
#   apt-get install -y --no-install-recommends slurmctld slurmd slurm-client munge python3
# Without Slurm it prints "skipping: Slurm not installed" and exits 0, or with
# MICROSURF_REQUIRE_SLURM=1 fails (exit 1). python3 (standard library only) compares run.json.
#
# Environment:
#   MICROSURF                the binary under test (default: target/release/microsurf of this
#                            repository, built with `cargo build --release` if missing)
#   MICROSURF_REQUIRE_SLURM  1: a missing Slurm, or not being root, is a failure, not a skip
#   SLURM_TEST_TIMEOUT       seconds to wait for the jobs (default 300)
#   SLURM_TEST_PORT          slurmctld's port; slurmd uses the next one (default 16817)
#   SLURM_TEST_KEEP          1: keep the temporary directory (state, logs, outputs)
#
# Nothing outside a temporary directory is changed except, when a munged has to be started:
# /run/munge is created (owner munge), /etc/munge/munge.key is created (mungekey --create) if
# missing and set to mode 0400, owner munge, and munged updates /var/lib/munge/munged.seed. slurm.conf is a temporary file named by SLURM_CONF, which every
# daemon, client and job of the test reads; /etc/slurm is not touched. Only the daemons this
# script started are stopped (by PID), at exit.
set -euo pipefail

export PATH="$PATH:/usr/sbin:/sbin"
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
shards=4
timeout=${SLURM_TEST_TIMEOUT:-300}
port=${SLURM_TEST_PORT:-16817}
t0=$SECONDS

say() { echo "slurm test: $*"; }
elapsed() { echo "$((SECONDS - t0)) s"; }

# ---------------------------------------------------------------------------------------------
# Skip or fail when the test cannot run here.
not_here() {
  if [[ ${MICROSURF_REQUIRE_SLURM:-0} == 1 ]]; then
    echo "FAIL: $1 (MICROSURF_REQUIRE_SLURM=1)" >&2
    [[ -n ${2:-} ]] && echo "$2" >&2
    exit 1
  fi
  echo "skipping: $1"
  exit 0
}

missing=()
for tool in sbatch squeue scontrol sinfo scancel slurmctld slurmd munged munge unmunge; do
  command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
done
if ((${#missing[@]})); then
  not_here "Slurm not installed" "missing: ${missing[*]}; install with: apt-get install -y --no-install-recommends slurmctld slurmd slurm-client munge python3"
fi
if [[ $(id -u) != 0 ]]; then
  not_here "the Slurm test needs root (it starts munged, slurmctld and slurmd)"
fi
for tool in python3 runuser cmp; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "FAIL: $tool not found (apt-get install -y --no-install-recommends python3)" >&2
    exit 1
  fi
done

# ---------------------------------------------------------------------------------------------
# The binary under test.
if [[ -n ${MICROSURF:-} ]]; then
  MICROSURF=$(realpath -m -- "$MICROSURF")
  [[ -x $MICROSURF ]] || { echo "FAIL: MICROSURF=$MICROSURF is not an executable" >&2; exit 1; }
else
  MICROSURF=$repo/target/release/microsurf
  if [[ ! -x $MICROSURF ]]; then
    if ! command -v cargo >/dev/null 2>&1 && [[ -x ${HOME:-/root}/.cargo/bin/cargo ]]; then
      export PATH="${HOME:-/root}/.cargo/bin:$PATH"
    fi
    say "building $MICROSURF (cargo build --release)"
    (cd "$repo" && cargo build --release)
  fi
fi
if ! "$MICROSURF" merge --help >/dev/null 2>&1; then
  echo "FAIL: $MICROSURF has no merge command (sharded runs are not built in)" >&2
  exit 1
fi
export MICROSURF

# ---------------------------------------------------------------------------------------------
# Bring-up and tear-down.
tmp=$(mktemp -d /tmp/microsurf-slurm-test.XXXXXX)
chmod 0755 "$tmp"
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/log" "$tmp/work"
export SLURM_CONF=$tmp/slurm.conf
ctld_pid='' slurmd_pid='' munged_pid=''
submitted=()
status=1

stop_pid() { # PID [child]: SIGTERM, wait up to 10 s, then SIGKILL
  local pid=$1 child=${2:-} i
  if ! kill -0 "$pid" 2>/dev/null; then
    [[ -z $child ]] || wait "$pid" 2>/dev/null || true
    return 0
  fi
  kill -TERM "$pid" 2>/dev/null || true
  for ((i = 0; i < 100; i++)); do
    if [[ ! -e /proc/$pid ]] || grep -q '^State:[[:space:]]*Z' "/proc/$pid/status" 2>/dev/null; then
      break
    fi
    sleep 0.1
  done
  if [[ -e /proc/$pid ]] && ! grep -q '^State:[[:space:]]*Z' "/proc/$pid/status" 2>/dev/null; then
    kill -KILL "$pid" 2>/dev/null || true
  fi
  [[ -z $child ]] || wait "$pid" 2>/dev/null || true
  return 0
}

show_logs() {
  local f
  echo "---- scontrol show job ----"
  for id in "${submitted[@]}"; do scontrol -o show job "$id" 2>&1 || true; done
  for f in "$tmp"/work/logs/* "$tmp"/work/single.log "$tmp"/log/*.log; do
    [[ -f $f ]] || continue
    echo "---- $f (last 40 lines) ----"
    tail -n 40 "$f"
  done
  for f in "$tmp"/log/*.out; do   # the daemons' own stderr: start-up errors before their logs
    [[ -s $f ]] || continue
    echo "---- $f (last 10 lines) ----"
    tail -n 10 "$f"
  done
}

cleanup() {
  local rc=$? i
  trap - EXIT INT TERM
  set +e
  if [[ $status != 0 ]]; then
    show_logs || true
  fi
  if [[ -n $ctld_pid ]] && ((${#submitted[@]})); then
    scancel "${submitted[@]}" 2>/dev/null || true
    for ((i = 0; i < 50; i++)); do   # let slurmd end the job steps before it stops
      [[ -z $(squeue -h -j "$(IFS=,; echo "${submitted[*]}")" 2>/dev/null) ]] && break
      sleep 0.2
    done
  fi
  [[ -n $slurmd_pid ]] && stop_pid "$slurmd_pid" child
  [[ -n $ctld_pid ]] && stop_pid "$ctld_pid" child
  [[ -n $munged_pid ]] && stop_pid "$munged_pid"
  if [[ ${SLURM_TEST_KEEP:-0} == 1 || $status != 0 ]]; then
    echo "slurm test: kept $tmp"
  else
    rm -rf "$tmp"
  fi
  ((rc == 0 && status != 0)) && rc=1
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

fail() {
  echo "FAIL: $* ($(elapsed))" >&2
  exit 1
}

wait_for() { # SECONDS DESCRIPTION COMMAND...: poll COMMAND every 0.2 s
  local limit=$1 what=$2 i
  shift 2
  for ((i = 0; i < limit * 5; i++)); do
    "$@" >/dev/null 2>&1 && return 0
    sleep 0.2
  done
  fail "$what did not happen within $limit s"
}

munge_works() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }

# munge: reuse a running munged, else start one.
if munge_works; then
  say "using the munged already running"
else
  mkdir -p /run/munge
  chown munge:munge /run/munge
  chmod 0755 /run/munge
  if [[ ! -f /etc/munge/munge.key ]]; then
    command -v mungekey >/dev/null 2>&1 || fail "/etc/munge/munge.key is missing and mungekey is not installed"
    mkdir -p /etc/munge
    mungekey --create --keyfile=/etc/munge/munge.key
  fi
  chown munge:munge /etc/munge/munge.key
  chmod 0400 /etc/munge/munge.key
  rm -f /run/munge/munged.pid
  install -o munge -g munge -m 0600 /dev/null "$tmp/log/munged.log"
  runuser -u munge -- munged --force --log-file="$tmp/log/munged.log" ||
    fail "munged did not start"
  wait_for 10 "munged writing its PID file" test -s /run/munge/munged.pid
  munged_pid=$(cat /run/munge/munged.pid)
  wait_for 10 "munged answering" munge_works
fi

# slurm.conf, with the node's CPUs and memory as slurmd -C reports them.
node_line=$(slurmd -C | awk "NR == 1")
cpus=$(sed -n 's/.*\bCPUs=\([0-9]*\).*/\1/p' <<<"$node_line")
mem=$(sed -n 's/.*\bRealMemory=\([0-9]*\).*/\1/p' <<<"$node_line")
[[ -n $cpus && -n $mem ]] || fail "cannot read CPUs and RealMemory from slurmd -C: $node_line"

cat >"$SLURM_CONF" <<EOF
# Single-node test cluster of tests/slurm/run.sh, on loopback, without cgroups or accounting.
ClusterName=microsurf-test
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerParameters=batch_sched_delay=0
MinJobAge=3600
ReturnToService=2
MpiDefault=none
MailProg=/bin/true
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D >"$tmp/log/slurmctld.out" 2>&1 &
ctld_pid=$!
wait_for 20 "slurmctld answering" scontrol ping
slurmd -D -N localhost >"$tmp/log/slurmd.out" 2>&1 &
slurmd_pid=$!
node_idle() { [[ $(sinfo -h -n localhost -o %T 2>/dev/null) == idle ]]; }
wait_for 30 "node localhost becoming idle" node_idle
say "single-node Slurm up ($cpus CPUs) in $(elapsed)"

# ---------------------------------------------------------------------------------------------
# The scene: gold, an ensemble of 4 tiles, 3 incident directions, a few seconds in one process.
work=$tmp/work
cat >"$work/scene.toml" <<'EOF'
seed = 7

[surface]
alpha = 0.3
correlation_length = 0.1
points = 16384
realizations = 4

[material]
channels = ["r", "g", "b"]
fresnel = "conductor"
preset = "gold"

[beam]
rays = 40000
theta_i_deg = [0, 40, 70]

[table]
theta_bins = 18
phi_bins = 36
EOF

# ---------------------------------------------------------------------------------------------
# The sharded run through Slurm.
read -r array_id merge_id < <(SHARDS="$work/shards" LOGS="$work/logs" \
  bash "$repo/examples/slurm/submit.sh" "$work/scene.toml" "$shards" "$work/merged")
[[ -n ${array_id:-} && -n ${merge_id:-} ]] || fail "submit.sh did not print the two job ids"
submitted=("$array_id" "$merge_id")
say "submitted array job $array_id ($shards shards) and merge job $merge_id"

jobs_pending() { # true while a job is queued or running, or squeue cannot tell
  local out
  out=$(squeue -h -j "$array_id,$merge_id" -o %i 2>/dev/null) || return 0
  [[ -n $out ]]
}
deadline=$((SECONDS + timeout))
while jobs_pending; do
  ((SECONDS < deadline)) || fail "the jobs did not finish within $timeout s"
  sleep 0.2
done
say "jobs finished in $(elapsed)"

job_ok() { # JOB EXPECTED_TASKS: every record COMPLETED with ExitCode=0:0
  local id=$1 want=$2 lines n
  lines=$(scontrol -o show job "$id" 2>&1) || fail "scontrol show job $id: $lines"
  n=$(grep -c 'JobState=' <<<"$lines" || true)
  ((n == want)) || fail "job $id has $n task records, expected $want"
  if grep -v 'JobState=COMPLETED .* ExitCode=0:0 ' <<<"$lines" | grep -q 'JobState='; then
    fail "job $id did not complete cleanly:$(awk '{ printf "\n  "; for (i = 1; i <= NF; i++) if ($i ~ /^(JobId|ArrayTaskId|JobState|Reason|ExitCode)=/) printf " %s", $i }' <<<"$lines")"
  fi
}
job_ok "$array_id" "$shards"
job_ok "$merge_id" 1

for ((k = 0; k < shards; k++)); do
  [[ -d $work/shards/shard-$k ]] || fail "shard directory $work/shards/shard-$k is missing"
done
for f in run.json table.csv table.exr lobes.png lobes.svg hemisphere.png hemisphere.svg spheres.png spheres.svg; do
  [[ -f $work/merged/$f ]] || fail "the merged run directory has no $f"
done

# ---------------------------------------------------------------------------------------------
# The one-process run, and the comparison.
"$MICROSURF" run "$work/scene.toml" --out "$work/single" --no-plots >"$work/single.log" 2>&1 ||
  fail "the one-process run failed (exit $?), see $work/single.log"

cmp "$work/single/table.csv" "$work/merged/table.csv" || fail "table.csv differs"
cmp "$work/single/table.exr" "$work/merged/table.exr" || fail "table.exr differs"
python3 - "$work/single/run.json" "$work/merged/run.json" <<'EOF' || fail "run.json differs (besides timing)"
import json, sys

def load(path):
    with open(path) as f:
        d = json.load(f)
    if "timing" not in d:
        sys.exit(f"{path} has no timing object")
    del d["timing"]
    return d

def diff(a, b, path="$"):
    if type(a) is not type(b):
        return [f"{path}: {a!r} vs {b!r}"]
    if isinstance(a, dict):
        out = [f"{path}.{k}: only in {'the one-process run' if k in a else 'the merged run'}"
               for k in sorted(set(a) ^ set(b))]
        for k in a:
            if k in b:
                out += diff(a[k], b[k], f"{path}.{k}")
        return out
    if isinstance(a, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} entries vs {len(b)}"]
        out = []
        for i, (x, y) in enumerate(zip(a, b)):
            out += diff(x, y, f"{path}[{i}]")
        return out
    return [] if a == b else [f"{path}: {a!r} (one process) vs {b!r} (merged)"]

single, merged = load(sys.argv[1]), load(sys.argv[2])
d = diff(single, merged)
if d:
    print("run.json differences (one-process vs merged), first 20:", *d[:20], sep="\n  ")
    sys.exit(1)
if list(single) != list(merged):
    print(f"run.json key order differs: {list(single)} vs {list(merged)}")
    sys.exit(1)
EOF

status=0
echo "PASS: $shards-shard Slurm run (array $array_id, merge $merge_id) equals the one-process run: table.csv, table.exr, run.json without timing ($(elapsed))"

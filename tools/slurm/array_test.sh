#!/usr/bin/env bash
# A one-node SLURM cluster on this machine runs the job array of docs/sweeps.md ("SLURM job
# array"): `saddle sweep scenarios/sweep-noise.toml --resume --shard auto` as a 4-task array.
# One task is cancelled mid-shard with `scancel` (SIGTERM: it must stop cleanly, exit 143 and
# leave the tables of its finished runs), requeued with `scontrol requeue` (same array task,
# same environment, so `--shard auto` picks the same shard and `--resume` flies the rest),
# then `saddle merge` joins the four folders and its `results.csv` and `sweep.json` must equal
# an unsharded sweep's byte for byte.
#
# Usage: tools/slurm/array_test.sh [SADDLE_BINARY]   (default: `saddle` on PATH)
#
# It installs Debian's `slurm-wlm` (slurmctld, slurmd, slurm-client) and `munge` when they are
# missing (root and apt-get needed) and runs munged, slurmctld and slurmd from a temporary folder with their own
# key, socket, ports, state and logs; nothing under /etc is changed, and every daemon it
# started is stopped on exit, however it exits.
#
# Exit codes: 0 passed; 1 failed (the message says what differed); 77 skipped, with a line
# `SKIPPED: <reason>` (not root, no apt-get, the install or a daemon failed, or
# SADDLE_SKIP_SLURM=1): the cluster could not be had, which says nothing about saddle.
set -uo pipefail

SKIP=77
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
saddle="${1:-saddle}"
sweep_file="$repo/scenarios/sweep-noise.toml"
tasks=4
started=$(date +%s)

say() { printf '[slurm-test %3ds] %s\n' "$(($(date +%s) - started))" "$*" >&2; }
skip() { printf 'SKIPPED: %s\n' "$*"; say "SKIPPED: $*"; exit "$SKIP"; }
fail() { printf 'FAILED: %s\n' "$*"; say "FAILED: $*"; dump_logs; exit 1; }

[ "${SADDLE_SKIP_SLURM:-0}" = 1 ] && skip "SADDLE_SKIP_SLURM=1"
if ! saddle="$(command -v "$saddle")"; then
    fail "no saddle binary at '${1:-saddle}'"
fi
[ -f "$sweep_file" ] || fail "no sweep file $sweep_file"

# --- the packages -------------------------------------------------------------------------
have_slurm() {
    command -v slurmctld && command -v slurmd && command -v sbatch && command -v munged
} >/dev/null 2>&1
if ! have_slurm; then
    [ "$(id -u)" = 0 ] || skip "slurm-wlm and munge are not installed and this is not root"
    command -v apt-get >/dev/null || skip "slurm-wlm and munge are not installed and there is no apt-get"
    say "installing slurm-wlm (slurmctld, slurmd, slurm-client) and munge from Debian's packages"
    export DEBIAN_FRONTEND=noninteractive
    apt_opts=(-y -qq -o DPkg::Lock::Timeout=120 --no-install-recommends)
    if ! { apt-get update -qq && apt-get install "${apt_opts[@]}" slurm-wlm munge; } \
        >/tmp/saddle-slurm-apt.log 2>&1; then
        tail -5 /tmp/saddle-slurm-apt.log >&2
        skip "apt-get could not install slurm-wlm and munge (log: /tmp/saddle-slurm-apt.log)"
    fi
    have_slurm || skip "slurm-wlm installed, but slurmctld, slurmd, sbatch or munged is missing"
    say "installed"
fi
[ "$(id -u)" = 0 ] || skip "slurmd must run as root to start jobs, and this is not root"

# --- the cluster --------------------------------------------------------------------------
T="$(mktemp -d /tmp/saddle-slurm.XXXXXX)" || skip "mktemp failed"
chmod 755 "$T"
mkdir -p "$T/munge" "$T/state" "$T/spool" "$T/log" "$T/work"
chmod 700 "$T/munge"
pids=()
cleanup() {
    local code=$?
    # Jobs first, while slurmd can still end their steps; then the daemons, by pid.
    if [ -n "${job:-}" ] && [ "${#pids[@]}" -ge 3 ]; then
        scancel "$job" 2>/dev/null
        for _ in $(seq 100); do squeue -h 2>/dev/null | grep -q . || break; sleep 0.1; done
    fi
    # slurmd, slurmctld, munged: the reverse of their start.
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        p=${pids[i]}
        kill "$p" 2>/dev/null
        for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$p" 2>/dev/null
    done
    # A job step that outlived slurmd: its processes name files under $T; their slurmstepd
    # is the parent.
    for d in /proc/[0-9]*; do
        p=${d#/proc/}
        cmd=$(tr '\0' ' ' <"$d/cmdline" 2>/dev/null) || continue
        [[ "$cmd" == *"$T/"* ]] || continue
        parent=$(awk '{print $4}' "$d/stat" 2>/dev/null)
        kill -9 "$p" 2>/dev/null
        [ "$(cat "/proc/$parent/comm" 2>/dev/null)" = slurmstepd ] && kill -9 "$parent" 2>/dev/null
    done
    if [ "${SADDLE_SLURM_KEEP:-0}" = 1 ]; then say "kept $T"; else rm -rf "$T"; fi
    exit "$code"
}
trap cleanup EXIT
trap 'exit 1' INT TERM HUP

dump_logs() {
    for f in "$T"/log/*.log; do
        [ -f "$f" ] || continue
        echo "--- $f (last 15 lines)" >&2
        tail -15 "$f" >&2
    done
}

# Reads a pid file that a daemon writes once it has detached.
wait_pid_file() {
    for _ in $(seq 100); do
        [ -s "$1" ] && { cat "$1"; return 0; }
        sleep 0.1
    done
    return 1
}

mungekey --create --keyfile="$T/munge/munge.key" --bits=1024 2>/dev/null \
    || { dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none && chmod 400 "$T/munge/munge.key"; } \
    || skip "cannot create a munge key"
socket="$T/munge/munge.sock"
munged --force --key-file="$T/munge/munge.key" --socket="$socket" \
    --pid-file="$T/munge/munged.pid" --log-file="$T/log/munged.log" \
    --seed-file="$T/munge/munged.seed" 2>"$T/log/munged.err" \
    || { cat "$T/log/munged.err" >&2; skip "munged did not start"; }
p=$(wait_pid_file "$T/munge/munged.pid") || skip "munged wrote no pid file"
pids+=("$p")

host="$(hostname -s)"
cpus="$(nproc)"
port=$((20000 + ($$ % 20000)))
export SLURM_CONF="$T/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=saddle-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
# No cgroups in a container: processes are tracked by parent pid, tasks are not bound.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
SwitchType=switch/none
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
# SIGTERM, then SIGKILL this many seconds later (a cluster's grace period).
KillWait=30
# Finished jobs stay known (and can be requeued) for this long.
MinJobAge=600
JobRequeue=1
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -i 2>"$T/log/slurmctld.err" || { cat "$T/log/slurmctld.err" >&2; skip "slurmctld did not start"; }
p=$(wait_pid_file "$T/slurmctld.pid") || { dump_logs; skip "slurmctld wrote no pid file"; }
pids+=("$p")
slurmd 2>"$T/log/slurmd.err" || { cat "$T/log/slurmd.err" >&2; dump_logs; skip "slurmd did not start"; }
p=$(wait_pid_file "$T/slurmd.pid") || { dump_logs; skip "slurmd wrote no pid file"; }
pids+=("$p")

node_up=0
for _ in $(seq 150); do
    state=$(sinfo -h -N -o '%T' 2>/dev/null | head -1)
    case "$state" in idle*|mixed*|allocated*) node_up=1; break ;; esac
    sleep 0.2
done
[ "$node_up" = 1 ] || { dump_logs; skip "the node did not come up (state '${state:-none}')"; }
say "cluster up: node $host, $cpus CPUs, slurmctld port $port ($(slurmctld -V))"

# --- the reference: the sweep unsharded ----------------------------------------------------
W="$T/work"
"$saddle" sweep "$sweep_file" --out "$W/whole" --threads "$cpus" >"$W/whole.out" 2>&1 \
    || { cat "$W/whole.out" >&2; fail "the unsharded sweep failed"; }
[ -f "$W/whole/results.csv" ] || fail "the unsharded sweep wrote no results.csv"
runs=$(($(wc -l <"$W/whole/results.csv") - 1))
per_task=$((runs / tasks))
say "unsharded sweep: $runs runs"

# --- the array of docs/sweeps.md -----------------------------------------------------------
# As documented, with one CPU a task (so two of the four run at once on two cores) and the
# exit code of saddle kept beside the shard (the batch shell outlives the SIGTERM to write it).
cat >"$W/job.sh" <<EOF
#!/bin/bash
#SBATCH --job-name=saddle-noise
#SBATCH --array=0-$((tasks - 1))
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=$W/task-%a.%j.out
trap 'echo "batch shell: SIGTERM"' TERM
"$saddle" sweep "$sweep_file" --resume --shard auto \\
  --threads "\${SLURM_CPUS_PER_TASK}" \\
  --out "$W/results/noise/shard-\${SLURM_ARRAY_TASK_ID}" &
pid=\$!
# wait returns early when the shell itself gets the signal: wait for saddle again.
while :; do wait "\$pid"; code=\$?; kill -0 "\$pid" 2>/dev/null || break; done
echo "\$code" >>"$W/code-\${SLURM_ARRAY_TASK_ID}"
exit "\$code"
EOF
job=$(sbatch --parsable "$W/job.sh") || { dump_logs; fail "sbatch refused the array job"; }
job=${job%%;*}
say "submitted array job $job (tasks 0-$((tasks - 1)))"

journal_rows() { if [ -f "$1/runs.jsonl" ]; then grep -c '' "$1/runs.jsonl"; else echo 0; fi; }
task_state() { scontrol -o show job "${job}_$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -1 | cut -d= -f2; }

# Task 2 is cancelled once its journal holds a run, while it is running: slurmd would kill a
# suspended job with SIGKILL at once, and the point is SIGTERM (then SIGKILL after KillWait)
# as a cluster sends it.
victim=2
vdir="$W/results/noise/shard-$victim"
deadline=$(($(date +%s) + 120))
until [ "$(journal_rows "$vdir")" -ge 1 ]; do
    [ "$(date +%s)" -lt "$deadline" ] || { dump_logs; fail "task $victim never started a run"; }
    sleep 0.05
done
scancel "${job}_$victim" || fail "scancel ${job}_$victim failed"
held=$(journal_rows "$vdir")
say "scancel ${job}_$victim with $held of $per_task runs in its journal"

# Every task ends: the three others complete, the victim is cancelled.
deadline=$(($(date +%s) + 180))
while squeue -h -j "$job" 2>/dev/null | grep -q .; do
    [ "$(date +%s)" -lt "$deadline" ] || { squeue >&2; dump_logs; fail "the array did not end in 180 s"; }
    sleep 0.2
done
code=$(tail -1 "$W/code-$victim" 2>/dev/null)
state=$(task_state "$victim")
say "task $victim: state $state, saddle exit code ${code:-none}"
[ "$code" = 143 ] || { cat "$W"/task-$victim.*.out >&2; fail "saddle stopped by scancel exited ${code:-nothing}, not 143 (128 + SIGTERM)"; }
grep -q "SIGTERM: no new run starts" "$W"/task-$victim.*.out \
    || fail "task $victim's output does not say that SIGTERM stopped it"
[ -f "$vdir/results.csv" ] || fail "shard $victim wrote no results.csv when SIGTERM stopped it"
rows=$(($(wc -l <"$vdir/results.csv") - 1))
say "shard $victim: $rows of $per_task runs in its tables after the cancel"
[ "$rows" -ge "$held" ] && [ "$rows" -lt "$per_task" ] \
    || fail "after the cancel, shard $victim's results.csv holds $rows runs (journal had $held of $per_task)"
for t in $(seq 0 $((tasks - 1))); do
    [ "$t" = "$victim" ] && continue
    [ "$(task_state "$t")" = COMPLETED ] || fail "task $t ended $(task_state "$t"), not COMPLETED"
done

# The merge of what there is names the missing runs and exits 2.
"$saddle" merge "$W"/results/noise/shard-* --out "$W/partial" >"$W/partial.out" 2>&1
code=$?
[ "$code" = 2 ] && grep -q "shard $victim/$tasks" "$W/partial.out" \
    || { cat "$W/partial.out" >&2; fail "the merge of the unfinished array exited $code without naming shard $victim/$tasks"; }

# The cancelled task again: the same array task (its environment, hence its shard), --resume.
# A requeued job is eligible only two minutes later; StartTime=now lifts that delay.
scontrol requeue "${job}_$victim" || fail "scontrol requeue ${job}_$victim failed"
scontrol update JobId="${job}_$victim" StartTime=now || fail "scontrol update StartTime=now failed"
say "requeued ${job}_$victim"
deadline=$(($(date +%s) + 60))
sleep 0.5
until [ "$(task_state "$victim")" = COMPLETED ]; do
    s=$(task_state "$victim")
    case "$s" in FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE)
        cat "$W"/task-$victim.*.out >&2; fail "the requeued task ended $s" ;;
    esac
    [ "$(date +%s)" -lt "$deadline" ] || { squeue >&2; dump_logs; scontrol -o show job "${job}_$victim" >&2; fail "the requeued task did not end in 60 s"; }
    sleep 0.2
done
[ "$(tail -1 "$W/code-$victim")" = 0 ] || fail "the requeued task's saddle exited $(tail -1 "$W/code-$victim")"
grep -q "of $per_task runs had finished; flying the" "$W"/task-$victim.*.out \
    || { cat "$W"/task-$victim.*.out >&2; fail "the requeued task did not resume its shard"; }
grep -q "shard $victim/$tasks from SLURM_ARRAY_TASK_ID" "$W"/task-$victim.*.out \
    || { cat "$W"/task-$victim.*.out >&2; fail "the requeued task did not take shard $victim/$tasks from SLURM"; }
say "requeued task resumed and completed"

# --- the merge equals the unsharded sweep -----------------------------------------------------
"$saddle" merge "$W"/results/noise/shard-* --out "$W/results/noise/all" >"$W/merge.out" 2>&1 \
    || { cat "$W/merge.out" >&2; fail "saddle merge failed"; }
for f in results.csv sweep.json; do
    cmp -s "$W/whole/$f" "$W/results/noise/all/$f" \
        || { diff "$W/whole/$f" "$W/results/noise/all/$f" | head -20 >&2; fail "merged $f differs from the unsharded sweep's"; }
done
say "PASSED: $tasks-task array, task $victim cancelled after $held runs and requeued; merged results.csv and sweep.json ($runs runs) equal the unsharded sweep's"
echo "PASSED in $(($(date +%s) - started)) s"

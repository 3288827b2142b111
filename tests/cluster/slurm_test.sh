#!/usr/bin/env bash
# The Slurm path of docs/cluster.md on a one-node cluster made here: munged, slurmctld and slurmd
# with a generated slurm.conf (ProctrackType=proctrack/linuxproc, TaskPlugin=task/none, all state
# under a temporary directory), started by this script and stopped by their PIDs.
#   1. the example delay sweep as an array of 4 tasks (deploy/slurm/submit.sh); one task is
#      cancelled after its first point, while its second runs;
#   2. `teleop sweep --merge` then names the missing point and exits 1;
#   3. the cancelled task is resubmitted (submit.sh --tasks 3), the dependent merge job runs:
#      summary.csv is byte-identical to a one-machine `teleop sweep` of the same file, and the points
#      finished before the cancel were not recomputed (metrics.json mtimes unchanged);
#   4. a finished task requeued by Slurm (`scontrol requeue`) reruns its shard, finds both of its
#      points done and touches nothing; its log (appended) shows both runs.
# Usage: tests/cluster/slurm_test.sh SOURCE_DIR BIN_DIR. Root. Exit 77 = skipped (not under CI=true).
set -euo pipefail
src=$(realpath "$1") bin=$(realpath "$2")
test_name=slurm_test
# shellcheck source=tests/cluster/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
[[ $(id -u) -eq 0 ]] || skip "needs root (slurmd runs jobs as root here)"
for c in munged slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
  command -v "$c" >/dev/null || skip "'$c' not found: install slurm-wlm and munge (scripts/install-deps.sh)"
done

tmp=$(mktemp -d /tmp/teleop-slurm-XXXXXX)
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  if [[ ${KEEP_SLURM_TMP:-0} == 1 ]]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fail() {
  echo "slurm_test: FAIL: $*" >&2
  for f in "$tmp"/slurmctld.log "$tmp"/slurmd.log "$tmp"/sweep/logs/*; do [[ -f $f ]] && { echo "== $f"; tail -n 15 "$f"; }; done >&2
  exit 1
}

# munge: a fresh key; the socket and state in $tmp.
mkdir -p "$tmp/munge" "$tmp/ctld" "$tmp/spool"
chmod 711 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
munged -F -f --socket="$tmp/munge/sock" --key-file="$tmp/munge/munge.key" --log-file="$tmp/munge/log" \
  --pid-file="$tmp/munge/pid" --seed-file="$tmp/munge/seed" >"$tmp/munge/out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [[ -S $tmp/munge/sock ]] && break; sleep 0.05; done
[[ -S $tmp/munge/sock ]] || fail "munged did not create its socket: $(cat "$tmp/munge/log" 2>/dev/null)"

node=$(hostname -s)
port=$((20000 + $$ % 20000))  # per-run ports: other test runs may have their own cluster
cat > "$tmp/slurm.conf" <<CONF
ClusterName=teleoptest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/sock
CredType=cred/munge
StateSaveLocation=$tmp/ctld
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdTimeout=30
KillWait=5
MinJobAge=600
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
t_up0=$(date +%s.%N)
slurmctld -D -i -f "$SLURM_CONF" >"$tmp/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$node" >"$tmp/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 200); do
  sinfo -h -N -o '%t' 2>/dev/null | grep -qE '^(idle|mix)' && break
  sleep 0.1
done
sinfo -h -N -o '%t' 2>/dev/null | grep -qE '^(idle|mix)' || fail "the node did not come up idle: $(sinfo -N 2>&1)"
echo "slurm_test: one-node cluster up in $(since "$t_up0") s (node $node, $(nproc) CPUs)"

job_state() { scontrol -o show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -1 | cut -d= -f2; }
wait_job_done() {  # JOB TIMEOUT_S: until every task of JOB left the queue's active states
  local s
  for _ in $(seq $(($2 * 10))); do
    s=$(squeue -h -j "$1" -o '%T' 2>/dev/null || true)
    [[ -z $s ]] && return 0
    sleep 0.1
  done
  fail "job $1 still '$s' after $2 s"
}

sweep=$src/examples/sweep_scara_delay.yaml
echo "slurm_test: one-machine reference: teleop sweep $sweep --out one --jobs 2"
"$bin/teleop" sweep "$sweep" --out "$tmp/one" --jobs 2 >"$tmp/one.log" 2>&1 || fail "one-machine sweep: $(tail -3 "$tmp/one.log")"

out=$tmp/sweep
t_sl0=$(date +%s.%N)
read -r _ array _ merge < <(TELEOP=$bin/teleop "$src/deploy/slurm/submit.sh" "$sweep" "$out" 4)
echo "slurm_test: submitted array $array (4 tasks) and merge $merge"
# Cancel task 3 (points p0003, p0007) once p0003 is finished, while p0007 runs.
for _ in $(seq 1200); do [[ -f $out/p0003/metrics.json ]] && break; sleep 0.05; done
[[ -f $out/p0003/metrics.json ]] || fail "task 3 did not finish its first point in 60 s"
scancel "${array}_3"
wait_job_done "$array" 180
[[ -f $out/p0007/metrics.json ]] && fail "task 3 finished p0007 before the cancel reached it (nothing was killed mid-run)"
echo "slurm_test: task ${array}_3 cancelled after p0003, during p0007; merge job $merge: $(job_state "$merge")"
for _ in $(seq 100); do [[ $(job_state "$merge") =~ ^(CANCELLED|PENDING)$ ]] && break; sleep 0.1; done
scancel "$merge" 2>/dev/null || true

set +e
"$bin/teleop" sweep "$sweep" --out "$out" --merge >"$tmp/merge1.log" 2>&1
rc=$?
set -e
cat "$tmp/merge1.log"
[[ $rc -eq 1 ]] || fail "--merge on the incomplete sweep exited $rc, not 1"
grep -q "missing (not run or not finished; rerun their shards): p0007$" "$tmp/merge1.log" || fail "--merge did not name p0007 alone"

declare -A mtime
for d in "$out"/p*/; do
  id=$(basename "$d")
  [[ -f $d/metrics.json ]] && mtime[$id]=$(stat -c %Y.%y "$d/metrics.json")
done
[[ ${#mtime[@]} -eq 7 ]] || fail "expected 7 finished points before the resubmission, found ${#mtime[@]}"

read -r _ array2 _ merge2 < <(TELEOP=$bin/teleop "$src/deploy/slurm/submit.sh" "$sweep" "$out" 4 --tasks 3)
echo "slurm_test: resubmitted task 3 as array $array2, merge $merge2"
wait_job_done "$array2" 180
wait_job_done "$merge2" 60
st=$(scontrol -o show job "$merge2" | grep -o 'JobState=[A-Z_]* \|ExitCode=[0-9:]*' | tr -d ' ' | tr '\n' ' ')
echo "slurm_test: merge job $merge2: $st"
[[ $st == *"JobState=COMPLETED"*"ExitCode=0:0"* ]] || fail "merge job did not complete with 0: $st"
grep -h "merge:" "$out"/logs/merge-"$merge2".log
grep -q "sweep shard 3/4: 2 of 8 points (1 already done, 1 to run)" "$out"/logs/sweep-"${array2}"_3.log ||
  fail "the resubmitted task did not skip its finished point: $(cat "$out"/logs/sweep-"${array2}"_3.log)"
for id in "${!mtime[@]}"; do
  [[ $(stat -c %Y.%y "$out/$id/metrics.json") == "${mtime[$id]}" ]] || fail "$id was recomputed (metrics.json mtime changed)"
done
echo "slurm_test: the 7 points finished before the cancel kept their metrics.json mtimes"
cmp "$out/summary.csv" "$tmp/one/summary.csv" || { diff "$out/summary.csv" "$tmp/one/summary.csv" | head; fail "summary.csv differs from the one-machine sweep"; }
echo "slurm_test: summary.csv ($(wc -l <"$out/summary.csv") lines) byte-identical to the one-machine sweep's"
ls -d "$out"/.p* 2>/dev/null && fail "working directories left in $out"

# 4. Requeue a finished task, as Slurm does after a node failure or preemption.
t0_mtime=$(stat -c %Y.%y "$out/p0000/metrics.json")
scontrol requeue "${array}_0" || fail "scontrol requeue ${array}_0 refused"
# Slurm holds a requeued job back (its begin time moves ~2 min ahead); start it now.
for _ in $(seq 50); do scontrol update JobId="${array}_0" StartTime=now && break; sleep 0.1; done
for _ in $(seq 600); do
  [[ $(grep -c "teleop-sweep: task 0 of 4" "$out/logs/sweep-${array}_0.log") -ge 2 ]] && \
    [[ -z $(squeue -h -j "${array}_0" -o %T 2>/dev/null) ]] && break
  sleep 0.1
done
grep -q "sweep shard 0/4: 2 of 8 points (2 already done, 0 to run)" "$out/logs/sweep-${array}_0.log" ||
  fail "the requeued task did not find its points done: $(tail -5 "$out/logs/sweep-${array}_0.log")"
grep -q "restart 1" "$out/logs/sweep-${array}_0.log" || fail "no 'restart 1' in the requeued task's log"
[[ $(stat -c %Y.%y "$out/p0000/metrics.json") == "$t0_mtime" ]] || fail "the requeue recomputed p0000"
echo "slurm_test: task ${array}_0 requeued: restart 1 found its 2 points done, nothing recomputed"
echo "slurm_test: PASS (Slurm part $(since "$t_sl0") s, whole test $(since "$t_start") s)"

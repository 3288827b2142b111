#!/usr/bin/env bash
# Runs inside the VM (tests/system/vm-run.sh): examples/scara_can.yaml end to end — teleop run with
# the slave's device on vcan0, two teleop-candrive joints — then the same with the drive process
# killed and restarted, and with an EMCY injected. Checks metrics.json and slave.csv; prints the
# numbers (TCG timing: functional checks, not performance).
# Usage: scara_can.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin=${1:?usage: scara_can.sh BIN_DIR SOURCE_DIR}
src=${2:?usage: scara_can.sh BIN_DIR SOURCE_DIR}
out=$(mktemp -d /tmp/scara_can.XXXXXX)
fails=0
drive_pid=""
cleanup() { [[ -n "$drive_pid" ]] && kill "$drive_pid" 2>/dev/null; wait 2>/dev/null; }
trap cleanup EXIT
# The drives keep their physical side (arm position, CiA 402 state, latched fault) in a state file:
# a killed and restarted teleop-candrive is a drive cut off the bus and reconnected (docs/devices.md).
state="$out/drives.state"
start_drive() {  # extra flags...; above the nodes' SCHED_FIFO 80: a real drive never waits for a CPU
  chrt -f 85 "$bin/teleop-candrive" --interface vcan0 --node 1:0 --node 2:1 --counts-per-rad 1000 --rated-torque-Nm 2 \
    --state-file "$state" "$@" >>"$out/candrive.log" 2>&1 &
  drive_pid=$!
}
uptime_s() { awk '{print $1}' /proc/uptime; }  # CLOCK_BOOTTIME, 10 ms resolution (= monotonic here)
check() {  # DIR ARGS... < python: on failure, show what the run left
  if python3 - "$@"; then :; else
    fails=$((fails + 1))
    echo "---- $1/metrics.json:"; cat "$1/metrics.json" 2>/dev/null | head -c 3000; echo
    for f in "$1"/*.log "$out/candrive.log"; do [[ -f $f ]] && { echo "---- $f (tail):"; tail -n 15 "$f"; }; done
  fi
}
runs=${SCARA_CAN_RUNS:-1234}  # which parts to run (debugging: SCARA_CAN_RUNS=1)

if [[ $runs == *1* ]]; then
# 1. 5 s: both drives reach operation enabled, the slave engages, positions flow both ways
rm -f "$state"; start_drive
"$bin/teleop" run "$src/examples/scara_can.yaml" --out "$out/run1" --quiet 2>&1 | tail -n 20
echo "run1: teleop run exit ${PIPESTATUS[0]}"
check "$out/run1" <<'PY'
import csv, json, sys
d = sys.argv[1]
m = json.load(open(d + "/metrics.json"))
rows = list(csv.DictReader(open(d + "/slave.csv")))
engaged = [r for r in rows if int(float(r["state"])) == 2]
first = float(engaged[0]["t_s"]) if engaged else float("nan")
moved = len({round(float(r["x0"]), 3) for r in engaged})
faults = [f["cause"] for f in m.get("faults", [])]
tr = m.get("tracking") or {}
print(f"run1: slave cycles {len(rows)}, engaged {len(engaged)} from t = {first:.2f} s, distinct slave x0 values {moved}, "
      f"tracking rms {tr.get('rms')} {tr.get('unit')}, overruns {m['overruns']}, faults {faults}")
def rng(rs, k):
    v = [float(r[k]) for r in rs]
    return f"[{min(v):.3f}, {max(v):.3f}]" if v else "[]"
print(f"run1: engaged ranges x0 {rng(engaged, 'x0')} x1 {rng(engaged, 'x1')} rx0 {rng(engaged, 'rx0')} "
      f"u0 {rng(engaged, 'u0')} u1 {rng(engaged, 'u1')}; all cycles x0 {rng(rows, 'x0')} x1 {rng(rows, 'x1')}")
print("run1: states over time", "".join(str(int(float(r["state"]))) for r in rows[::10]))
s = json.load(open(d + "/slave.json"))
dc = s.get("device_counters", {})
cpu = {r: json.load(open(f"{d}/{r}.json")).get("cpu", {}) for r in ("master", "slave")}
print("run1: CAN counters " + ", ".join(f"{k} {dc.get(k)}" for k in ("syncs", "tpdo1", "pdo_missing", "pdo_late", "pdo_lost",
      "rx_kernel_dropped", "rx_rejected", "heartbeat_lost", "own_stalls", "enabled", "tx_failed")))
print(f"run1: slave loop {s['cycles']} cycles, overruns {s['overruns']}, lateness us {s['lateness_us']}; CPU per cycle us: "
      + ", ".join(f"{r} process {c.get('process_cpu_per_cycle_us', float('nan')):.0f} (loop thread {c.get('loop_thread_cpu_per_cycle_us', float('nan')):.0f})" for r, c in cpu.items()))
# Every TPDO that did not come in its SYNC window came later (late): none lost, none dropped by the kernel;
# both drives enabled once.
ok = (len(engaged) > 0.3 * len(rows) and moved > 20 and not any(c.startswith("device ") or "device_fault" in c for c in faults)
      and dc.get("pdo_lost") == 0 and dc.get("rx_kernel_dropped") == 0 and dc.get("enabled") == 2 and dc.get("syncs", 0) > 0
      and dc.get("tpdo1", 0) >= 2 * (dc.get("syncs", 0) - 50))
print("ok   run1" if ok else "FAIL run1"); sys.exit(0 if ok else 1)
PY
kill "$drive_pid" 2>/dev/null; wait "$drive_pid" 2>/dev/null; drive_pid=""
fi

if [[ $runs == *2* ]]; then
# 2. kill -9 the drives at ~6 s, restart 1.5 s later from their state file: safe within 3 heartbeat
#    periods; the drives come back in Fault (their RPDO deadline expired while they were away) and the
#    adapter brings them back through fault reset; the slave re-engages through alignment
rm -f "$state"; start_drive
"$bin/teleop" run "$src/examples/scara_can.yaml" --out "$out/run2" --duration 12 --quiet &
run=$!
sleep 6
t_kill=$(uptime_s); kill -9 "$drive_pid"; wait "$drive_pid" 2>/dev/null
sleep 1.5
t_restart=$(uptime_s); start_drive
wait "$run"
echo "run2: teleop run exit $? (kill at uptime $t_kill, restart at $t_restart)"
check "$out/run2" "$t_kill" "$t_restart" <<'PY'
import csv, json, sys
d, t_kill, t_restart = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
m = json.load(open(d + "/metrics.json"))
rows = list(csv.DictReader(open(d + "/slave.csv")))
st = lambda r: int(float(r["state"]))
after_kill = [r for r in rows if float(r["t_mono_s"]) >= t_kill]
safe = next((r for r in after_kill if st(r) in (3, 4)), None)
dt_ms = (float(safe["t_mono_s"]) - t_kill) * 1e3 if safe else float("inf")
after_restart = [r for r in rows if float(r["t_mono_s"]) >= t_restart]
re = next((i for i, r in enumerate(after_restart) if st(r) == 2), None)
step = 0.0
if re is not None:
    seg = after_restart[max(re - 50, 0):re + 200]
    for a, b in zip(seg, seg[1:]):
        step = max(step, abs(float(b["u0"]) - float(a["u0"])), abs(float(b["u1"]) - float(a["u1"])))
faults = [f["cause"] for f in m.get("faults", [])]
hb = [c for c in faults if "heartbeat lost node" in c]
rpdo_timeout = [c for c in faults if "code 0x8250 (RPDO timeout)" in c]
dc = json.load(open(d + "/slave.json")).get("device_counters", {})
# A jump is a step well beyond what the engaged loop itself makes: compare with the largest step in
# the second before the kill (same run).
before = [r for r in rows if t_kill - 1.0 <= float(r["t_mono_s"]) < t_kill and st(r) == 2]
step_before = max((max(abs(float(b["u0"]) - float(a["u0"])), abs(float(b["u1"]) - float(a["u1"])))
                   for a, b in zip(before, before[1:])), default=float("nan"))
print(f"run2: safe {dt_ms:.0f} ms after the kill (heartbeat 200 ms: 3 periods = 600 ms; /proc/uptime has 10 ms steps), "
      f"re-engaged {'%.2f s after the restart' % (float(after_restart[re]['t_mono_s']) - t_restart) if re is not None else 'NEVER'}, "
      f"largest command step around re-engagement {step:.3f} V (engaged, the second before the kill: {step_before:.3f} V), heartbeat faults {hb[:2]}, drive faults on return {rpdo_timeout[:2]}, "
      f"fault_resets {dc.get('fault_resets')}, enabled {dc.get('enabled')} (after a fault reset {dc.get('enabled_after_fault_reset')})")
ok = (dt_ms <= 600 + 10 and re is not None and len(hb) > 0 and len(rpdo_timeout) > 0
      and dc.get("enabled_after_fault_reset", 0) >= 2 and step <= max(3 * step_before, 2.0))
print("ok   run2" if ok else "FAIL run2"); sys.exit(0 if ok else 1)
PY
kill "$drive_pid" 2>/dev/null; wait "$drive_pid" 2>/dev/null; drive_pid=""
fi

if [[ $runs == *3* ]]; then
# 3. EMCY on node 2 at 4 s: safe, cause with the code
rm -f "$state"; start_drive --fault-node 2 --emcy-at 4 --emcy-code 0x2310
"$bin/teleop" run "$src/examples/scara_can.yaml" --out "$out/run3" --duration 7 --quiet
echo "run3: teleop run exit $?"
check "$out/run3" <<'PY'
import csv, json, sys
d = sys.argv[1]
m = json.load(open(d + "/metrics.json"))
faults = [f["cause"] for f in m.get("faults", [])]
emcy = [c for c in faults if "EMCY node 2 code 0x2310" in c]
rows = list(csv.DictReader(open(d + "/slave.csv")))
print(f"run3: EMCY faults {emcy[:1]}, slave states seen {sorted({int(float(r['state'])) for r in rows})}")
ok = len(emcy) > 0
print("ok   run3" if ok else "FAIL run3"); sys.exit(0 if ok else 1)
PY
kill "$drive_pid" 2>/dev/null; wait "$drive_pid" 2>/dev/null; drive_pid=""
fi

if [[ $runs == *4* ]]; then
# 4. bad input: a node id out of range -> exit 2 naming the key; no vcan interface -> exit 2
"$bin/teleop" run "$src/examples/scara_can.yaml" --out "$out/bad1" --set 'slave.device.nodes=[{id: 128, joint: 0}]' >"$out/bad1.err" 2>&1
rc=$?; echo "bad id: exit $rc: $(head -c 200 "$out/bad1.err")"
[[ $rc == 2 ]] && grep -q "slave.device.nodes\[0\].id" "$out/bad1.err" && echo "ok   bad id" || { echo "FAIL bad id"; fails=$((fails + 1)); }
"$bin/teleop" run "$src/examples/scara_can.yaml" --out "$out/bad2" --set slave.device.interface=vcan7 >"$out/bad2.err" 2>&1
rc=$?; echo "missing interface: exit $rc: $(head -c 200 "$out/bad2.err")"
[[ $rc == 2 ]] && grep -q "slave.device.interface" "$out/bad2.err" && echo "ok   missing interface" || { echo "FAIL missing interface"; fails=$((fails + 1)); }
fi

if ((fails)); then echo "scara_can: $fails check(s) failed (logs in $out)"; exit 1; fi
echo "scara_can: all checks passed"

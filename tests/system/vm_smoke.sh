#!/usr/bin/env bash
# Runs inside the VM (tests/system/vm-run.sh): the kernel facilities the system tests rely on, and a
# can-utils round trip on vcan0 (a frame sent with cansend is received by candump, id and payload).
set -euo pipefail
fails=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fails=$((fails + 1)); fi; }

for m in can_raw vcan comedi_test; do
  check "module $m loaded" "grep -q '^$m ' /proc/modules"
done
check "vcan0 exists and is a CAN link (type 280)" "[[ \$(cat /sys/class/net/vcan0/type) == 280 ]]"
check "vcan0 is up" "ip link show vcan0 | grep -q '[<,]UP[,>]'"
check "/dev/comedi0 exists (comedi_test)" "[[ -c /dev/comedi0 ]]"
probe=./.vm-smoke-write-probe
check "writes to the shared tree succeed (in-memory overlay)" "echo x > $probe && [[ \$(cat $probe) == x ]] && rm $probe"

# One frame through the bus: candump (filtered on the id) must print exactly the frame cansend sent.
# cansend is repeated until candump has it, because candump may not be bound yet when the first goes.
roundtrip() {
  local frame=$1 filter=$2 out
  out=$(mktemp)
  candump -L -n 1 -T 10000 "vcan0,$filter" >"$out" &
  local pid=$!
  for _ in $(seq 1 100); do
    kill -0 "$pid" 2>/dev/null || break
    cansend vcan0 "$frame"
    sleep 0.1
  done
  wait "$pid" || true
  local got
  got=$(awk '{print $2, $3}' "$out")
  rm -f "$out"
  echo "     sent '$frame', candump printed '$got'"
  [[ "$got" == "vcan0 $frame" ]]
}
check "cansend -> candump, standard id" "roundtrip 123#DEADBEEF 123:7FF"
check "cansend -> candump, extended id" "roundtrip 1F334455#1122334455667788 1F334455:1FFFFFFF"
check "cansend -> candump, RTR frame" "roundtrip 7FF#R 7FF:7FF"

if ((fails)); then echo "vm_smoke: $fails check(s) failed"; exit 1; fi
echo "vm_smoke: all checks passed"

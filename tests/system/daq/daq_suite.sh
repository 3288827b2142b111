#!/usr/bin/env bash
# Runs inside the VM (one boot for the whole DAQ suite): the hw/daq system tests on comedi_test, then
# `teleop run examples/scara_daq.yaml` as a functional check of the chain (both node processes, DDS,
# the slave's commands out on AO 0/1 and its positions back on AI 0/1). comedi_test's loopback is no
# arm (x = 0.25 rad/V · u), so the run uses gains it is stable with (P+I, no D: loop gain 0.5 per
# cycle) and, because the emulated CPU stalls, 100 Hz with lenient DDS deadlines and staleness.
# Usage: daq_suite.sh TEST_BINARY [TELEOP_BINARY]
set -uo pipefail
status=0
"$1" --gtest_brief=1 || status=1
if [[ -n "${2:-}" ]]; then
  here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
  gains=()
  for link in link1 link2; do
    gains+=(--set "scheme.gains.$link.kp=2" --set "scheme.gains.$link.ki=2" --set "scheme.gains.$link.kd=0")
  done
  echo "== teleop run examples/scara_daq.yaml (comedi_test) =="
  if "$2" run "$here/../../../examples/scara_daq.yaml" --out /tmp/scara_daq --duration 5 \
      --set master.rate_hz=100 --set slave.rate_hz=100 "${gains[@]}" \
      --set dds.deadline_ms=500 --set dds.lease_ms=1000 \
      --set master.stale_timeout_ms=500 --set slave.stale_timeout_ms=500; then
    echo "scara_daq: run ok"
  else
    echo "scara_daq: run FAILED (exit $?)"
    status=1
  fi
fi
exit $status

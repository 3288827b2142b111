#!/usr/bin/env bash
# The README's first command: install, build, and run the default experiment (or the one named).
#   scripts/run-example.sh [CONFIG] [--out DIR] [teleop run flags...]
# --out defaults to runs/<config name>; TELEOP_SKIP_BUILD=1 skips install + build (tests, reruns).
set -euo pipefail
cd "$(dirname "$0")/.."
cfg=examples/scara_pid.yaml
if [[ $# -gt 0 && "$1" != -* ]]; then cfg=$1; shift; fi
name=$(basename "$cfg" .yaml)
out="runs/$name"
rest=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) [[ $# -ge 2 ]] || { echo "run-example.sh: --out needs a directory" >&2; exit 2; }; out=$2; shift 2 ;;
    --out=*) out=${1#--out=}; shift ;;
    *) rest+=("$1"); shift ;;
  esac
done
[[ "${TELEOP_SKIP_BUILD:-0}" == 1 ]] || bash scripts/build.sh release
exec build/bin/teleop run "$cfg" --out "$out" "${rest[@]}"

#!/usr/bin/env bash
# The README's first command: install, build, and run the default experiment (or the one named).
#   scripts/run-example.sh [CONFIG] [teleop run flags...]
set -euo pipefail
cd "$(dirname "$0")/.."
cfg=${1:-examples/scara_pid.yaml}
shift || true
bash scripts/build.sh release
name=$(basename "$cfg" .yaml)
exec build/bin/teleop run "$cfg" --out "runs/$name" "$@"

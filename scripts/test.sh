#!/usr/bin/env bash
# The README's second command: install, build (release with -Werror, plus the ASan/UBSan build of the
# unit tests) and run the whole suite with ctest. Ends with ctest's summary line. The suite includes
# the label `cluster` (tests/cluster/: a one-node Slurm cluster, the container image, the multi-host
# guide on the netns testbed; root): about 1.5 min, 3.5 min when the container base tarball is not
# cached yet in /var/tmp/teleop-container. Skipped (not failed) without root or the tools, except
# under CI=true.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
jobs=$(nproc)
cmake --preset ci >/dev/null
cmake --build --preset ci -j "$jobs"
if [[ "${TELEOP_SKIP_ASAN:-0}" != 1 ]]; then
  cmake --preset asan >/dev/null
  cmake --build --preset asan -j "$jobs"
fi
status=0
echo "== ASan/UBSan unit tests =="
if [[ "${TELEOP_SKIP_ASAN:-0}" != 1 ]]; then
  (cd build-asan && ctest -L unit -LE python -j "$jobs" --output-on-failure --timeout 300) || status=1
fi
echo "== full suite (release) =="
(cd build && ctest -j "$jobs" --output-on-failure --timeout 900) || status=1
exit $status

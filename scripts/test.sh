#!/usr/bin/env bash
# The README's second command: install, build (release with -Werror, plus the ASan/UBSan build of the
# unit tests) and run the whole suite with ctest, the QEMU real-kernel tests (label `system`,
# tests/system) included. Ends with ctest's summary line.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --with-vm   # qemu, kernel, busybox, can-utils, libcomedi: the `system` tests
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

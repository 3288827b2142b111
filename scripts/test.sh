#!/usr/bin/env bash
# The README's second command: install, build (release with -Werror, plus the ASan/UBSan build of the
# unit tests) and run the whole suite with ctest, the QEMU real-kernel tests (label `system`,
# tests/system) included. Prints how long each stage took and the ten slowest tests of each ctest
# run (so a CI run that grows says where), and ends with the stage table and ctest's summary line.
# The suite includes the label `cluster` (tests/cluster/: a one-node Slurm cluster, the container
# image, the multi-host guide on the netns testbed; root): about 1.5 min, 3.5 min when the container
# base tarball is not cached yet in /var/tmp/teleop-container.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
stages=()
stage_t0=0
begin() { echo "== $1 =="; stage_name=$1; stage_t0=$(date +%s.%N); }
end() {
  local s
  s=$(awk -v a="$stage_t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  stages+=("$(printf '%-28s %8s s' "$stage_name" "$s")")
  echo "== $stage_name: $s s =="
}
# The ten slowest tests of a ctest run, from its log (lines "  n/N Test  #k: NAME ....   Passed   1.23 sec").
slowest() {
  echo "-- ten slowest tests ($1) --"
  # awk, not head: head closing the pipe early would fail the pipeline (pipefail) and end the script.
  sed -n 's/^ *[0-9]*\/[0-9]* Test *#[0-9]*: \([^ ]*\) .* \([0-9.]*\) sec$/\2 \1/p' "$2" | sort -rn |
    awk 'NR <= 10 { printf "  %8.2f s  %s\n", $1, $2 }'
}
logs=$(mktemp -d /tmp/teleop-test-sh-XXXXXX)
trap 'rm -rf "$logs"' EXIT

begin "deps"
bash scripts/install-deps.sh --with-vm   # qemu, kernel, busybox, can-utils, libcomedi: the `system` tests
end
begin "configure + build (release)"
cmake --preset ci >/dev/null
cmake --build --preset ci -j "$jobs"
end
if [[ "${TELEOP_SKIP_ASAN:-0}" != 1 ]]; then
  begin "asan build"
  cmake --preset asan >/dev/null
  cmake --build --preset asan -j "$jobs"
  end
fi
status=0
if [[ "${TELEOP_SKIP_ASAN:-0}" != 1 ]]; then
  begin "asan unit tests"
  # The 10^4 random TDPA cases take 100 s under ASan even at -O1 (6 s in release, where the suite
  # below runs them); everything else runs under ASan/UBSan.
  asan_skip='Tdpa\.ObservedEnergyNeverNegativeUnderDelayJitterAndLoss'
  (cd build-asan && ctest -L unit -LE python -E "$asan_skip" -j "$jobs" --output-on-failure --timeout 300) 2>&1 | tee "$logs/asan.log" ||
    status=1
  end
  slowest "asan unit tests" "$logs/asan.log"
fi
begin "full suite (release)"
(cd build && ctest -j "$jobs" --output-on-failure --timeout 900) 2>&1 | tee "$logs/full.log" || status=1
end
slowest "full suite" "$logs/full.log"
echo "-- stage times --"
printf '  %s\n' "${stages[@]}"
grep -E '^[0-9]+% tests passed' "$logs/full.log" | tail -1 || true
exit $status

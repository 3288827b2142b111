# Sourced by the tests/cluster/*_test.sh scripts: the one skip policy of the shell tests (the twin of
# tests/unit/capability.hpp) and a stopwatch. Set `test_name` before sourcing.
t_start=$(date +%s.%N)
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
# A missing capability: under CI=true (which has it) a failure, elsewhere a skip (exit 77) with the reason.
skip() {
  if [[ ${CI:-} == true ]]; then echo "$test_name: FAIL (CI=true, cannot skip): $*" >&2; exit 1; fi
  echo "$test_name: SKIPPED: $*"; exit 77
}

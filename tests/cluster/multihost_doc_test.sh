#!/usr/bin/env bash
# Runs docs/multi-host.md as written: every fenced block whose info string is
# `sh multi-host HOST` (HOST = master, slave or emulator; a trailing `&` = a process the guide
# leaves running in its own terminal) runs, in document order, in the netns testbed's namespace
# for that host (deploy/netns-testbed.sh: NAME-m, NAME-e, NAME-s stand for three machines joined
# only by veth pairs, no shared loopback), in a working directory of its own per host. The
# `sh multi-host env` block is the one the reader edits: the test sets the same variables to the
# testbed's names instead (and fails if the doc's block names a variable it does not set).
# Background processes still running at the end of their section get SIGINT (the guide's Ctrl-C)
# and must exit 0. Section 2 (relay mode, one LAN) runs with the testbed's m0 and s0 joined by a
# kernel bridge: the LAN switch of the guide. Checks: every block exits 0, and the RTT p50 each
# section prints is within 100..105 ms (50 ms each way + the direct round trip, ~1 ms).
# Usage: tests/cluster/multihost_doc_test.sh SOURCE_DIR BIN_DIR. Root. Exit 77 = skipped.
set -euo pipefail
src=$(realpath "$1") bin=$(realpath "$2")
doc=$src/docs/multi-host.md
test_name=multihost_doc_test
# shellcheck source=tests/cluster/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
[[ $(id -u) -eq 0 ]] || skip "needs root (network namespaces)"
command -v ip >/dev/null || skip "iproute2 missing"
fail() { echo "multihost_doc_test: FAIL: $*" >&2; exit 1; }

tmp=$(mktemp -d /tmp/teleop-multihost-XXXXXX)
tb=mh$(($$ % 100000))
declare -A pgid_of=()
cleanup() {
  local g
  for g in "${!pgid_of[@]}"; do kill -KILL -- "-$g" 2>/dev/null || true; done
  "$src/deploy/netns-testbed.sh" down "$tb" >/dev/null 2>&1 || true
  if [[ ${KEEP_MULTIHOST_TMP:-0} == 1 ]]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
"$src/deploy/netns-testbed.sh" up "$tb" >/dev/null
declare -A ns=([master]=$tb-m [emulator]=$tb-e [slave]=$tb-s)
for h in master emulator slave; do mkdir -p "$tmp/$h"; done

# The testbed's values for the env block's variables.
declare -A var=([BIN]=$bin [EXP]=$src/examples/scara_pid.yaml [MASTER_IF]=eth0 [MASTER_IP]=10.77.0.1
                [SLAVE_IF]=eth0 [SLAVE_IP]=10.77.0.2 [EMU_MASTER_IF]=m0 [EMU_SLAVE_IF]=s0)
env_args=()
for k in "${!var[@]}"; do env_args+=("$k=${var[$k]}"); done

# Blocks: "SECTION<TAB>HOST<TAB>BG<TAB>FILE" per block, the block's text in FILE.
python3 - "$doc" "$tmp/blocks" > "$tmp/index" <<'PY'
import re, sys, os
doc, out = sys.argv[1], sys.argv[2]
os.makedirs(out)
section, block, info, n = "0", None, None, 0
for line in open(doc):
    if block is None:
        m = re.match(r"^## (\d+)\.", line)
        if m: section = m.group(1)
        m = re.match(r"^```sh multi-host (\w+)( &)?\s*$", line)
        if m: block, info = [], (m.group(1), "1" if m.group(2) else "0")
    elif line.startswith("```"):
        n += 1
        path = os.path.join(out, "%02d.sh" % n)
        open(path, "w").write("".join(block))
        print("\t".join([section, info[0], info[1], path]))
        block = None
    else:
        block.append(line)
PY
[[ $(wc -l <"$tmp/index") -ge 8 ]] || fail "found only $(wc -l <"$tmp/index") 'sh multi-host' blocks in $doc"

stop_background() {  # SIGINT (Ctrl-C) to what still runs, then each must exit 0
  local g rc
  for g in "${!pgid_of[@]}"; do
    kill -0 "$g" 2>/dev/null && kill -INT -- "-$g" 2>/dev/null
    for _ in $(seq 200); do kill -0 "$g" 2>/dev/null || break; sleep 0.1; done
    rc=0; wait "$g" || rc=$?
    [[ $rc -eq 0 ]] || { tail -n 8 "${pgid_of[$g]}.log"; fail "background block ${pgid_of[$g]} exited $rc"; }
    echo "multihost_doc_test:   background $(basename "${pgid_of[$g]}") exited 0"
    unset "pgid_of[$g]"
  done
}

cur_section=""
rtts=()
while IFS=$'\t' read -r section host bg file; do
  if [[ $host == env ]]; then
    # The reader's block must set exactly the variables the test maps.
    names=$(grep -o '\b[A-Z_][A-Z0-9_]*=' "$file" | tr -d = | sort -u | tr '\n' ' ')
    want=$(printf '%s\n' "${!var[@]}" | sort | tr '\n' ' ')
    [[ $names == "$want" ]] || fail "the env block sets '$names', the test maps '$want'"
    continue
  fi
  [[ -n ${ns[$host]:-} ]] || fail "block $file: unknown host '$host'"
  if [[ $section != "$cur_section" ]]; then
    stop_background
    if [[ $section == 2 ]]; then
      "$src/deploy/netns-testbed.sh" bridge "$tb" >/dev/null
      echo "multihost_doc_test: section 2 on one LAN: the testbed's m0 and s0 bridged (the switch)"
    fi
    cur_section=$section
  fi
  echo "multihost_doc_test: [section $section] on $host$([[ $bg == 1 ]] && echo ' (left running)'): $(head -n 1 "$file" | cut -c1-90)"
  run=(ip netns exec "${ns[$host]}" env "${env_args[@]}" HOME="$tmp/$host" bash -euo pipefail "$file")
  if [[ $bg == 1 ]]; then
    (cd "$tmp/$host" && exec setsid "${run[@]}") >"$file.log" 2>&1 &
    pgid_of[$!]=$file
  else
    (cd "$tmp/$host" && "${run[@]}") >"$file.log" 2>&1 || { tail -n 12 "$file.log"; fail "block $file on $host failed"; }
    if grep -q "^rtt p50" "$file.log"; then
      line=$(grep "^rtt p50" "$file.log")
      echo "multihost_doc_test:   $line"
      rtts+=("$(awk '{ print $3 }' <<<"$line")")
    fi
  fi
done <"$tmp/index"
stop_background
[[ ${#rtts[@]} -eq 2 ]] || fail "expected an RTT line from each of the two sections, got ${#rtts[@]}"
for r in "${rtts[@]}"; do
  awk -v p="$r" 'BEGIN { exit !(p >= 100 && p <= 105) }' || fail "RTT p50 $r ms outside 100..105 ms (50 ms each way)"
done
echo "multihost_doc_test: PASS: $(wc -l <"$tmp/index") blocks, RTT p50 link ${rtts[0]} ms, relay ${rtts[1]} ms ($(since "$t_start") s)"

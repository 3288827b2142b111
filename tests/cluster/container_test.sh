#!/usr/bin/env bash
# The container image and the compose topology (deploy/container/), tested where no registry is
# reachable and `podman run` may not work:
#   1. a Debian 12 base image made by mmdebstrap (cached as a tarball in $TELEOP_CONTAINER_CACHE,
#      default /var/tmp/teleop-container, so CI pays for it once) and `podman import`;
#   2. the runtime image built from the Containerfile (`podman build --isolation chroot`,
#      PREBUILT = the executables in BIN_DIR); its size and user are printed;
#   3. the compose topology: with a working `podman run`, `podman compose up`; otherwise the
#      service commands of compose.yaml run from the image's own filesystem (`podman image mount`)
#      as chroot'ed processes in the netns testbed's namespaces (deploy/netns-testbed.sh): first
#      master and slave over a kernel bridge (the direct RTT), then master / netem (link mode,
#      50 ms each way) / slave: RTT p50 within 3 ms of 100 ms + the direct RTT; the nodes' files are
#      owned by the image's non-root user.
# Usage: tests/cluster/container_test.sh SOURCE_DIR BIN_DIR. Root. Exit 77 = skipped (not under CI=true).
set -euo pipefail
src=$(realpath "$1") bin=$(realpath "$2")
test_name=container_test
# shellcheck source=tests/cluster/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
[[ $(id -u) -eq 0 ]] || skip "needs root (image mount, network namespaces, chroot)"
for c in podman mmdebstrap ip chroot unshare python3; do
  command -v "$c" >/dev/null || skip "'$c' not found: install podman and mmdebstrap (scripts/install-deps.sh)"
done
for e in teleop teleop-master teleop-slave teleop-netem; do [[ -x $bin/$e ]] || skip "$bin/$e not built"; done

tmp=$(mktemp -d /tmp/teleop-container-XXXXXX)
tb=ct$(($$ % 100000))
image=localhost/teleop:test-$$
pids=()
mounted=""
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  "$src/deploy/netns-testbed.sh" down "$tb" >/dev/null 2>&1 || true
  [[ -n $mounted ]] && podman image unmount "$image" >/dev/null 2>&1 || true
  podman rmi -f "$image" >/dev/null 2>&1 || true
  if [[ ${KEEP_CONTAINER_TMP:-0} == 1 ]]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fail() { echo "container_test: FAIL: $*" >&2; exit 1; }

# 1. Base image: Debian 12 minbase plus the runtime packages (install-deps.sh --runtime then finds
#    them installed, so the image build needs no network). Keyed by the package list.
runtime_pkgs=$(sed -n 's/^  pkgs=(\(lib[^)]*\))$/\1/p' "$src/scripts/install-deps.sh" | head -n 1)
[[ -n $runtime_pkgs ]] || fail "no --runtime package list in scripts/install-deps.sh"
key=$(echo "bookworm minbase $runtime_pkgs" | sha256sum | cut -c1-12)
cache=${TELEOP_CONTAINER_CACHE:-/var/tmp/teleop-container}
tarball=$cache/debian12-$key.tar
base=localhost/teleop-base:$key
mkdir -p "$cache"
t0=$(date +%s.%N)
if [[ ! -s $tarball ]]; then
  mirror=$(sed -n 's/^URIs: *\(http[^ ]*debian\/*\)$/\1/p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -n 1)
  mirror=${mirror:-http://deb.debian.org/debian}
  echo "container_test: mmdebstrap bookworm ($runtime_pkgs) from $mirror -> $tarball"
  mmdebstrap --quiet --format=tar --variant=minbase --include="${runtime_pkgs// /,}" bookworm "$tarball.part" "$mirror" ||
    fail "mmdebstrap failed"
  mv "$tarball.part" "$tarball"
  echo "container_test: base tarball made in $(since "$t0") s"
else
  echo "container_test: base tarball cached: $tarball"
fi
podman image exists "$base" || podman import -q "$tarball" "$base" >/dev/null || fail "podman import failed"

# 2. The runtime image from the Containerfile, the executables copied in (PREBUILT).
ctx=$tmp/ctx
mkdir -p "$ctx/scripts" "$ctx/deploy" "$ctx/prebuilt"
cp "$src/scripts/install-deps.sh" "$ctx/scripts/"
cp -r "$src/examples" "$ctx/"
cp -r "$src/deploy/cyclone" "$src/deploy/container" "$ctx/deploy/"
for e in teleop teleop-master teleop-slave teleop-netem; do cp "$bin/$e" "$ctx/prebuilt/"; done
t0=$(date +%s.%N)
podman build -q --isolation chroot --layers=false -f "$ctx/deploy/container/Containerfile" --build-arg BASE="$base" \
  --build-arg PREBUILT=prebuilt -t "$image" "$ctx" >"$tmp/build.log" 2>&1 || { tail -20 "$tmp/build.log"; fail "podman build failed"; }
size=$(podman image inspect --format '{{.Size}}' "$image")
user=$(podman image inspect --format '{{.Config.User}}' "$image")
basesize=$(podman image inspect --format '{{.Size}}' "$base")
echo "container_test: built $image in $(since "$t0") s: $((size / 1000000)) MB (base $((basesize / 1000000)) MB), user '$user'"
[[ $user == teleop ]] || fail "the image's user is '$user', not teleop"

svc_field() {  # SERVICE command|environment: one argument (or KEY=VALUE) per line
  python3 - "$src/deploy/container/compose.yaml" "$1" "$2" <<'PY'
import sys, yaml
v = yaml.safe_load(open(sys.argv[1]))["services"][sys.argv[2]].get(sys.argv[3], [])
for a in (["%s=%s" % kv for kv in v.items()] if isinstance(v, dict) else v):
    print(a)
PY
}

if timeout 60 podman run --rm --network none "$image" true >"$tmp/run.log" 2>&1; then
  # Not exercised on the development VM (podman run fails there): the path for machines where it works.
  if podman compose version >/dev/null 2>&1; then compose=(podman compose)
  elif command -v podman-compose >/dev/null; then compose=(podman-compose)
  else fail "podman run works but neither 'podman compose' nor podman-compose is installed (scripts/install-deps.sh)"; fi
  echo "container_test: path: ${compose[*]} up (podman run works here)"
  proj=teleopct$$
  cd "$src/deploy/container"
  TELEOP_IMAGE=$image timeout 300 "${compose[@]}" -p "$proj" -f compose.yaml up master netem slave >"$tmp/compose.log" 2>&1 ||
    { tail -20 "$tmp/compose.log"; fail "compose up failed"; }
  vol=$(podman volume inspect --format '{{.Mountpoint}}' "${proj}_runs")
  p50=$(python3 -c "import json,sys; print('%.2f' % json.load(open(sys.argv[1]))['rtt_ms']['p50'])" "$vol/compose/master.json")
  owner=$(stat -c %u "$vol/compose/master.csv")
  TELEOP_IMAGE=$image "${compose[@]}" -p "$proj" -f compose.yaml down -v >/dev/null 2>&1 || true
  echo "container_test: compose RTT p50 $p50 ms (50 ms each way; no direct baseline on this path), master.csv uid $owner"
  awk -v p="$p50" 'BEGIN { exit !(p >= 100 && p <= 106) }' || fail "RTT p50 $p50 ms not within [100, 106] ms"
  [[ $owner == 10001 ]] || fail "master.csv owned by uid $owner, not teleop (10001)"
  echo "container_test: PASS ($(since "$t_start") s)"
  exit 0
fi
echo "container_test: path: chroot'ed processes from the image's filesystem in netns testbed $tb" \
     "(podman run cannot start a container here: $(tail -n 1 "$tmp/run.log" | cut -c1-120))"

root=$(podman image mount "$image")
mounted=1
[[ -x $root/opt/teleop/bin/teleop-master ]] || fail "no /opt/teleop/bin/teleop-master in the image"
getcap_out=$(python3 -c "import os,sys; print(len(os.getxattr(sys.argv[1], 'security.capability')))" \
  "$root/opt/teleop/bin/teleop-netem" 2>/dev/null || echo 0)
runs=$tmp/runs
mkdir -p "$runs"
chown 10001:10001 "$runs"
"$src/deploy/netns-testbed.sh" up "$tb" >/dev/null

# SERVICE NETNS LOG root|image-user ENV...: the compose service's command and environment (then
# ENV...) from the image root in the namespace, with /runs = $runs, its own /proc, /dev and /tmp;
# root = the service's `user: "0"` (the entrypoint drops to teleop), image-user = the image's USER.
# Sets last_pid.
start_service() {
  local svc=$1 ns=$2 log=$3 as_user=$4
  shift 4
  local -a cmd envs
  mapfile -t cmd < <(svc_field "$svc" command)
  mapfile -t envs < <(svc_field "$svc" environment)
  local spec=""
  [[ $as_user == image-user ]] && spec="--userspec=10001:10001 --groups=10001"
  ip netns exec "$ns" env -i PATH=/opt/teleop/bin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/home/teleop "${envs[@]}" "$@" \
    unshare --mount --propagation private /bin/sh -c '
      r=$1 runs=$2 spec=$3; shift 3
      mount --bind "$runs" "$r/runs" && mount -t proc proc "$r/proc" && mount --rbind /dev "$r/dev" &&
        mount -t tmpfs tmpfs "$r/tmp" || exit 125
      exec /usr/sbin/chroot $spec "$r" /opt/teleop/bin/teleop-entrypoint "$@"' sh "$root" "$runs" "$spec" "${cmd[@]}" \
    >"$log" 2>&1 &
  last_pid=$!
  pids+=("$last_pid")
}
wait_pid() {  # PID TIMEOUT_S -> exit code
  for _ in $(seq $(($2 * 10))); do kill -0 "$1" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$1" 2>/dev/null && { kill "$1"; sleep 1; }
  local rc=0
  wait "$1" || rc=$?
  return $rc
}
json_p50() { python3 -c "import json,sys; print('%.2f' % json.load(open(sys.argv[1]))['rtt_ms']['p50'])" "$1"; }

# The compose services write to /runs/compose; each run here gets its own copy of the directory.
run_topology() {  # NAME with_netem(0|1)
  local name=$1 with_netem=$2 ps pm pn="" rc
  start_service slave "$tb-s" "$tmp/$name-slave.log" root
  ps=$last_pid
  if [[ $with_netem == 1 ]]; then
    start_service netem "$tb-e" "$tmp/$name-netem.log" image-user TELEOP_LINK_IFS=m0,s0
    pn=$last_pid
  fi
  start_service master "$tb-m" "$tmp/$name-master.log" root
  pm=$last_pid
  rc=0; wait_pid "$pm" 90 || rc=$?; [[ $rc -eq 0 ]] || { tail -5 "$tmp/$name-master.log"; fail "$name: master exited $rc"; }
  rc=0; wait_pid "$ps" 30 || rc=$?; [[ $rc -eq 0 ]] || { tail -5 "$tmp/$name-slave.log"; fail "$name: slave exited $rc"; }
  if [[ -n $pn ]]; then
    kill -0 "$pn" 2>/dev/null || { tail -5 "$tmp/$name-netem.log"; fail "$name: netem died early"; }
    kill -TERM "$pn"; rc=0; wait_pid "$pn" 20 || rc=$?
    [[ $rc -eq 0 ]] || { tail -5 "$tmp/$name-netem.log"; fail "$name: netem exited $rc"; }
  fi
  mv "$runs/compose" "$runs/$name"
}

t0=$(date +%s.%N)
"$src/deploy/netns-testbed.sh" bridge "$tb" >/dev/null
run_topology direct 0
"$src/deploy/netns-testbed.sh" unbridge "$tb" >/dev/null
direct=$(json_p50 "$runs/direct/master.json")
echo "container_test: direct (kernel bridge, no emulator): RTT p50 $direct ms"
run_topology link 1
p50=$(json_p50 "$runs/link/master.json")
echo "container_test: master / netem (link, 50 ms each way) / slave: RTT p50 $p50 ms; expected $direct + 100 +- 3 ms"
awk -v p="$p50" -v d="$direct" 'BEGIN { e = p - (100 + d); exit !(e <= 3 && e >= -3) }' ||
  fail "RTT p50 $p50 ms is not within 3 ms of 100 + $direct ms"
grep -q '"mode": "link"' "$runs/link/netem.json" || fail "netem.json does not say link mode"
for f in "$runs/link/master.csv" "$runs/link/slave.csv" "$runs/link/netem.json"; do
  [[ $(stat -c %u "$f") == 10001 ]] || fail "$f is owned by uid $(stat -c %u "$f"), not the image's user teleop (10001)"
done
echo "container_test: master.csv, slave.csv and netem.json written by uid 10001 (teleop), not root;" \
     "teleop-netem's file capability: $([[ $getcap_out -gt 0 ]] && echo present || echo absent)"
echo "container_test: topology runs $(since "$t0") s"
echo "container_test: PASS ($(since "$t_start") s)"

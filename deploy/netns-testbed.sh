#!/usr/bin/env bash
# The netns testbed: three network namespaces on one host, the emulator in the middle.
#
#   NAME-m  eth0 10.77.0.1/24 ── veth ── m0  NAME-e  s0 ── veth ── eth0 10.77.0.2/24  NAME-s
#   (teleop-master)                     (teleop-netem --link m0,s0)          (teleop-slave)
#
# m0 and s0 carry no address: the emulator forwards every Ethernet frame between them (ARP, DDS
# discovery, data), so the only path between master and slave is through the emulated network.
#
#   deploy/netns-testbed.sh up NAME       create (fails if NAME-* exist)
#   deploy/netns-testbed.sh down NAME     delete (the veths go with their namespaces)
#   deploy/netns-testbed.sh status NAME   show the interfaces
#   deploy/netns-testbed.sh bridge NAME   join m0 and s0 by a kernel bridge instead (a baseline
#                                         without the emulator; `unbridge NAME` removes it)
# Then: teleop run examples/scara_pid.yaml --out runs/tb --testbed NAME --netem-m2s "delay 50ms"
#
# Needs root (or CAP_SYS_ADMIN + CAP_NET_ADMIN) and iproute2. NAME: 1..12 lowercase letters/digits.
set -euo pipefail

usage() { sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
[[ $# -ge 2 ]] || usage
cmd=$1 name=$2
[[ $name =~ ^[a-z0-9]{1,12}$ ]] || { echo "netns-testbed: NAME '$name' must be 1..12 lowercase letters or digits" >&2; exit 2; }
m=$name-m e=$name-e s=$name-s
SUBNET=${TESTBED_SUBNET:-10.77.0}

exists() { [[ -e /run/netns/$1 ]]; }

up() {
  for ns in "$m" "$e" "$s"; do
    if exists "$ns"; then echo "netns-testbed: namespace $ns already exists (down $name first)" >&2; exit 1; fi
  done
  # On any failure below, remove what was made (never leave half a testbed behind).
  trap 'down >/dev/null 2>&1 || true' ERR
  for ns in "$m" "$e" "$s"; do ip netns add "$ns"; ip -n "$ns" link set lo up; done
  # Temporary names in the root namespace must be unique per testbed; renamed on the move.
  ip link add "tb${name}a" type veth peer name "tb${name}b"
  ip link set "tb${name}a" netns "$m" name eth0
  ip link set "tb${name}b" netns "$e" name m0
  ip link add "tb${name}c" type veth peer name "tb${name}d"
  ip link set "tb${name}c" netns "$e" name s0
  ip link set "tb${name}d" netns "$s" name eth0
  ip -n "$m" addr add "$SUBNET.1/24" dev eth0
  ip -n "$s" addr add "$SUBNET.2/24" dev eth0
  for l in "$m:eth0" "$e:m0" "$e:s0" "$s:eth0"; do ip -n "${l%%:*}" link set "${l#*:}" up; done
  # DDS multicast discovery leaves through eth0 (the only interface besides lo).
  ip -n "$m" route add 224.0.0.0/4 dev eth0
  ip -n "$s" route add 224.0.0.0/4 dev eth0
  trap - ERR
  echo "testbed $name up: $m (eth0 $SUBNET.1) -- m0 [$e] s0 -- $s (eth0 $SUBNET.2)"
}

down() {
  local rc=0
  for ns in "$m" "$e" "$s"; do
    if exists "$ns"; then ip netns del "$ns" || rc=1; fi
  done
  return $rc
}

case $cmd in
  up) up ;;
  down) down; echo "testbed $name down" ;;
  status)
    for ns in "$m" "$e" "$s"; do echo "== $ns"; ip -n "$ns" -br addr 2>/dev/null || echo "(absent)"; done ;;
  bridge)
    ip -n "$e" link add br0 type bridge
    ip -n "$e" link set m0 master br0
    ip -n "$e" link set s0 master br0
    ip -n "$e" link set br0 up
    echo "testbed $name: m0 and s0 bridged by the kernel (no emulator)" ;;
  unbridge)
    ip -n "$e" link del br0
    echo "testbed $name: bridge removed" ;;
  *) usage ;;
esac

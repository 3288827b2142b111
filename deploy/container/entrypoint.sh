#!/bin/sh
# The image's entrypoint: network set-up that needs root, then the command as the user `teleop`.
#   TELEOP_ADDR=10.78.0.1/24  an address of the node's own on eth0 (root + CAP_NET_ADMIN), plus a
#       multicast route out of eth0 for DDS discovery. Link mode joins two container networks at
#       layer 2 through the emulator, so master and slave need addresses in one subnet that no
#       engine's IPAM hands out: this is it (then dds.interface=10.78.0.1).
#   TELEOP_LINK_SUBNETS="10.78.1.0/24 10.78.2.0/24"  for teleop-netem: the interface on each
#       network (master side first) becomes `--link IF_MASTER,IF_SLAVE`; when an engine ignored the
#       subnets, eth0,eth1 (the networks in the order listed in compose.yaml)
#   TELEOP_LINK_IFS="m0,s0"  the interfaces, named
# Run as root, it drops to `teleop` (uid 10001) before exec; run as `teleop`, it only execs.
set -eu
if [ "$(id -u)" = 0 ] && [ -n "${TELEOP_ADDR:-}" ]; then
  ip addr replace "$TELEOP_ADDR" dev eth0
  ip route replace 224.0.0.0/4 dev eth0
fi
if [ "${1:-}" = teleop-netem ] && [ -n "${TELEOP_LINK_SUBNETS:-}" ] && [ -z "${TELEOP_LINK_IFS:-}" ]; then
  ifs=""
  for net in $TELEOP_LINK_SUBNETS; do
    i=$(ip -o -4 route show "$net" | sed -n 's/.* dev \([^ ]*\).*/\1/p' | head -n 1)
    [ -n "$i" ] || { ifs=""; break; }
    ifs="${ifs:+$ifs,}$i"
  done
  if [ -z "$ifs" ]; then
    echo "entrypoint: no interfaces on $TELEOP_LINK_SUBNETS (subnets not applied?): using eth0,eth1" >&2
    ifs=eth0,eth1
  fi
  TELEOP_LINK_IFS=$ifs
fi
if [ -n "${TELEOP_LINK_IFS:-}" ] && [ "${1:-}" = teleop-netem ]; then
  shift
  set -- teleop-netem --link "$TELEOP_LINK_IFS" "$@"
fi
if [ "$(id -u)" = 0 ]; then
  exec setpriv --reuid=teleop --regid=teleop --init-groups -- "$@"
fi
exec "$@"

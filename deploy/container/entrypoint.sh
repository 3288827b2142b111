#!/bin/sh
# The image's entrypoint: network set-up that needs root, then the command as the user `teleop`.
#   TELEOP_ROUTES="10.78.0.128/25 224.0.0.0/4"  on-link routes via eth0 (root + CAP_NET_ADMIN):
#       link mode bridges two container networks at layer 2, so each node must reach the other
#       half of the subnet (and DDS multicast discovery) directly on eth0, not through a gateway
#   TELEOP_LINK_SUBNETS="10.78.0.0/25 10.78.0.128/25"  for teleop-netem: find the interface on
#       each network and add `--link IF_MASTER,IF_SLAVE` (interface names depend on the engine)
#   TELEOP_LINK_IFS="m0,s0"  the same with the names given
# Run as root, it drops to `teleop` (uid 10001) before exec; run as `teleop`, it only execs.
set -eu
if [ "$(id -u)" = 0 ] && [ -n "${TELEOP_ROUTES:-}" ]; then
  for r in $TELEOP_ROUTES; do ip route replace "$r" dev eth0; done
fi
if [ -n "${TELEOP_LINK_SUBNETS:-}" ] && [ -z "${TELEOP_LINK_IFS:-}" ]; then
  ifs=""
  for net in $TELEOP_LINK_SUBNETS; do
    # The interface holding an address of this network (ip -o: "2: eth0 inet 10.78.0.3/25 ...").
    i=$(ip -o -4 route show "$net" | sed -n 's/.* dev \([^ ]*\).*/\1/p' | head -n 1)
    [ -n "$i" ] || { echo "entrypoint: no interface on $net" >&2; exit 2; }
    ifs="${ifs:+$ifs,}$i"
  done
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

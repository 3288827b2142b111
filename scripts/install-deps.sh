#!/usr/bin/env bash
# Idempotent installer of the Debian packages the project builds and tests with.
# Usage: scripts/install-deps.sh [--with-vm]   (as root; uses sudo otherwise)
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config git
      cyclonedds-dev cyclonedds-tools libeigen3-dev libyaml-cpp-dev libcli11-dev
      libspdlog-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev
      python3 python3-matplotlib iproute2 openssl
      libslicot-dev liblapack-dev libblas-dev gfortran)
if [[ "${1:-}" == "--with-vm" ]]; then
  pkgs+=(qemu-system-x86 busybox-static linux-image-amd64 can-utils libcomedi-dev)
fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then exit 0; fi
SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

#!/usr/bin/env bash
# Idempotent installer of the Debian packages the project builds and tests with.
# Usage: scripts/install-deps.sh [--with-vm | --build | --runtime]   (as root; uses sudo otherwise)
#   (none)     build and test: also slurm-wlm + munge (tests/cluster/slurm_test.sh) and podman +
#              mmdebstrap (tests/cluster/container_test.sh)
#   --build    build only (the container image's builder stage, deploy/container/Containerfile)
#   --runtime  only the shared libraries the executables load, setcap and ip (the image's runtime stage)
set -euo pipefail
if [[ "${1:-}" == "--runtime" ]]; then
  # One line: tests/cluster/container_test.sh reads this list for the image's base.
  pkgs=(libddsc0debian libyaml-cpp0.7 libspdlog1.10 libfmt9 libssl3 libcap2-bin iproute2 libcomedi0 libslicot0 liblapack3 libblas3 libgfortran5 libcpp-httplib0.11 libjs-dygraphs)
else
pkgs=(build-essential cmake ninja-build pkg-config git
      cyclonedds-dev cyclonedds-tools libeigen3-dev libyaml-cpp-dev libcli11-dev
      libspdlog-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev
      python3 python3-matplotlib iproute2 openssl libcomedi-dev
      libslicot-dev liblapack-dev libblas-dev gfortran
      libcpp-httplib-dev libjs-dygraphs)
# libcpp-httplib-dev + libjs-dygraphs: the web view (teleop view, teleop run --view);
# chromium: its test renders the page headless (tests/integration/view_test.cpp).
if [[ "${1:-}" != "--build" ]]; then pkgs+=(slurm-wlm munge podman podman-compose mmdebstrap chromium); fi
if [[ "${1:-}" == "--with-vm" ]]; then
  pkgs+=(qemu-system-x86 busybox-static linux-image-amd64 can-utils cpio kmod)
fi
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
if [[ "${1:-}" == "--runtime" ]]; then $SUDO apt-get clean; $SUDO rm -rf /var/lib/apt/lists/*; fi

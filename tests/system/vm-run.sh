#!/usr/bin/env bash
# vm-run.sh — run one command inside a stock Debian kernel under QEMU, for the tests that need kernel
# drivers this host may lack (SocketCAN vcan, Comedi comedi_test).
#
# Usage:
#   tests/system/vm-run.sh [--timeout S] [--mem MiB] [--vcan NAMES] [--cache-dir DIR] [--log FILE] \
#                          -- CMD [ARGS...]
#
# What it does:
#   - kernel and modules from the installed Debian package (linux-image-amd64): /boot/vmlinuz-<ver>,
#     /lib/modules/<ver> (newest version, or TELEOP_VM_KERNEL=/boot/vmlinuz-<ver>);
#   - builds a busybox (busybox-static) initramfs with the modules below and caches it in the cache
#     dir (default <repo>/build/vm); it is rebuilt when busybox, a module or this script changes;
#   - boots qemu-system-x86_64 (TCG, 2 vCPUs, -nographic, serial console on stdio), through the
#     kernel's PVH entry from the uncompressed vmlinux it extracts once into the cache dir (halves the
#     boot under TCG; TELEOP_VM_NO_PVH=1 boots the bzImage as it is);
#   - insmods virtio/9p/overlay, can-dev, can, can-raw, vcan, comedi, comedi_test (dependencies and
#     order from `modinfo -F depends`); comedi_test attaches itself as /dev/comedi0;
#   - shares the host's / read-only over 9p with an in-memory overlay (tmpfs) on top, so writes in the
#     VM succeed and vanish at power-off (/tmp included: it shows the host's); /dev, /proc, /sys,
#     /run, /dev/shm are the VM's own;
#   - creates vcan0 (up; --vcan NAMES for others, comma-separated, "" for none) and brings lo up
#     with the host's iproute2 `ip` (busybox ip cannot add a vcan link);
#   - runs CMD ARGS in the caller's working directory with the caller's environment, stdin /dev/null,
#     prints its output (stdout and stderr, merged by the serial line), prints a result marker
#     `TELEOP-VM-RESULT rc=N` on the serial console and powers off.
#
# Exit status: the command's exit status; 124 = timeout (the VM was killed, message on stderr);
# 125 = the VM could not boot or set up (the console log is printed); 77 = skipped because QEMU cannot
# run here at all (no qemu-system-x86_64 or no kernel image) — under CI=true that is exit 125 instead,
# because `scripts/install-deps.sh --with-vm` installs both; 2 = bad usage.
# The whole console log of the last run is kept at --log (default <cache-dir>/console.log).
#
# Example: tests/system/vm-run.sh --timeout 60 -- build/bin/test-system-daq --gtest_brief=1
# In CMake (tests/system/CMakeLists.txt): teleop_vm_test(NAME x COMMAND $<TARGET_FILE:t> [TIMEOUT s]).
set -euo pipefail

readonly RC_TIMEOUT=124 RC_VM=125 RC_SKIP=77
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)

timeout_s=120
mem_mib=1024
vcans=vcan0
cache_dir=${TELEOP_VM_CACHE_DIR:-$repo/build/vm}
log_file=""
usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}" >&2; exit 2; }
while (($#)); do
  case "$1" in
    --timeout) timeout_s=${2:?}; shift 2 ;;
    --mem) mem_mib=${2:?}; shift 2 ;;
    --vcan) vcans=$2; shift 2 ;;
    --cache-dir) cache_dir=${2:?}; shift 2 ;;
    --log) log_file=${2:?}; shift 2 ;;
    --) shift; break ;;
    -h|--help) usage ;;
    *) echo "vm-run: unknown option '$1' (expected --timeout/--mem/--vcan/--cache-dir/--log, then -- CMD)" >&2; exit 2 ;;
  esac
done
(($#)) || { echo "vm-run: no command given (usage: vm-run.sh [--timeout S] -- CMD ARGS...)" >&2; exit 2; }
[[ $timeout_s =~ ^[0-9]+$ && $timeout_s -gt 0 ]] || { echo "vm-run: --timeout '$timeout_s' must be a positive integer (s)" >&2; exit 2; }
[[ $vcans =~ ^([a-z][a-z0-9]{0,14}(,[a-z][a-z0-9]{0,14})*)?$ ]] || { echo "vm-run: --vcan '$vcans' must be comma-separated interface names (e.g. vcan0,vcan1)" >&2; exit 2; }
[[ $mem_mib =~ ^[0-9]+$ && $mem_mib -ge 256 ]] || { echo "vm-run: --mem '$mem_mib' must be an integer >= 256 (MiB)" >&2; exit 2; }

# QEMU cannot run at all: skip locally, fail in CI (where install-deps.sh --with-vm provides it).
cannot_run() {
  if [[ "${CI:-}" == true ]]; then
    echo "vm-run: FAIL: $1 (CI=true: run scripts/install-deps.sh --with-vm)" >&2; exit $RC_VM
  fi
  echo "vm-run: SKIP: $1 (install with scripts/install-deps.sh --with-vm)" >&2; exit $RC_SKIP
}
qemu=${QEMU:-qemu-system-x86_64}
command -v "$qemu" >/dev/null || cannot_run "no QEMU binary '$qemu' on PATH"
if [[ -n "${TELEOP_VM_KERNEL:-}" ]]; then
  kernel=$TELEOP_VM_KERNEL
else
  kernel=$(ls -1 /boot/vmlinuz-* 2>/dev/null | sort -V | tail -n 1 || true)
fi
[[ -n "$kernel" && -r "$kernel" ]] || cannot_run "no readable kernel image /boot/vmlinuz-* (package linux-image-amd64)"
kver=${kernel##*/vmlinuz-}
moddir=/lib/modules/$kver
[[ -d "$moddir" ]] || { echo "vm-run: FAIL: kernel $kernel has no modules in $moddir (reinstall linux-image-$kver)" >&2; exit $RC_VM; }
# From here on a problem is a broken setup, not a missing capability: fail.
busybox=${TELEOP_VM_BUSYBOX:-/bin/busybox}
if [[ ! -x "$busybox" ]] || readelf -l "$busybox" 2>/dev/null | grep -q 'program interpreter'; then
  echo "vm-run: FAIL: $busybox is not a static busybox (package busybox-static)" >&2; exit $RC_VM
fi
command -v cpio >/dev/null || { echo "vm-run: FAIL: cpio is missing (package cpio)" >&2; exit $RC_VM; }
command -v modinfo >/dev/null || { echo "vm-run: FAIL: modinfo is missing (package kmod)" >&2; exit $RC_VM; }

# Modules in load order: every module after its dependencies (modinfo depends), each once.
wanted=(virtio_pci 9pnet_virtio 9p overlay can-dev can can-raw vcan comedi comedi_test)
order=()
declare -A seen=()
add_module() {
  local m=$1 name file deps d
  name=${m//-/_}
  [[ -n "${seen[$name]:-}" ]] && return 0
  seen[$name]=1
  file=$(modinfo -k "$kver" -F filename "$m" 2>/dev/null) || { echo "vm-run: FAIL: kernel $kver has no module $m" >&2; exit $RC_VM; }
  [[ "$file" == "(builtin)" ]] && return 0
  [[ "$file" == *.ko ]] || { echo "vm-run: FAIL: module $file is compressed; busybox insmod needs .ko" >&2; exit $RC_VM; }
  deps=$(modinfo -k "$kver" -F depends "$m")
  for d in ${deps//,/ }; do add_module "$d"; done
  order+=("$file")
}
for m in "${wanted[@]}"; do add_module "$m"; done

# The guest's /init. It only reads the command file named on the kernel command line, so one cached
# initramfs serves every run.
init_script=$(cat <<'INIT'
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
fail() { echo "TELEOP-VM-SETUP-FAILED: $*"; echo "TELEOP-VM-RESULT rc=125"; poweroff -f; }
for m in $(cat /modules.order); do
  insmod "/modules/$m" || fail "insmod $m"
done
run=""; vcans=""
for a in $(cat /proc/cmdline); do
  case "$a" in teleop.run=*) run=${a#teleop.run=} ;; teleop.vcan=*) vcans=${a#teleop.vcan=} ;; esac
done
[ -n "$run" ] || fail "no teleop.run= on the kernel command line"
mkdir -p /lower /rw /root
mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=512000,cache=loose hostroot /lower || fail "mount 9p"
mount -t tmpfs -o mode=0755 rw /rw && mkdir -p /rw/upper /rw/work
mount -t overlay -o lowerdir=/lower,upperdir=/rw/upper,workdir=/rw/work overlay /root || fail "mount overlay"
mount -t proc proc /root/proc
mount -t sysfs sys /root/sys
mount -t devtmpfs dev /root/dev
mkdir -p /root/dev/pts /root/dev/shm
mount -t devpts devpts /root/dev/pts
mount -t tmpfs tmpfs /root/dev/shm
# /tmp stays the overlay's (the host's /tmp, writes in memory): a checkout or build under /tmp —
# as a CI clone may be — must stay visible to the command.
mount -t tmpfs tmpfs /root/run
# The run directory lives in the host's /tmp: make it visible again under the fresh /tmp.
rundir=${run%/*}
mkdir -p "/root$rundir" && mount --bind "/lower$rundir" "/root$rundir" || fail "bind $rundir"
chroot /root /bin/sh -c 'PATH=/usr/sbin:/usr/bin:/sbin:/bin; ip link set lo up' || fail "bring lo up with the host's ip"
for v in $(echo "$vcans" | tr , ' '); do
  chroot /root /bin/sh -c "PATH=/usr/sbin:/usr/bin:/sbin:/bin; ip link add dev $v type vcan && ip link set $v up" ||
    fail "create $v with the host's ip"
done
echo "TELEOP-VM-BEGIN"
chroot /root /bin/bash "$run" </dev/null
rc=$?
echo "TELEOP-VM-RESULT rc=$rc"
poweroff -f
INIT
)

mkdir -p "$cache_dir"
cache_dir=$(cd "$cache_dir" && pwd)
key=$( {
  echo "$kver"; printf '%s\n' "$init_script"
  stat -L -c '%n %s %Y' "$busybox" "${order[@]}"
} | sha256sum | cut -c1-16)
initrd=$cache_dir/initramfs-$key.cpio
if [[ ! -f "$initrd" ]]; then
  stage=$(mktemp -d "$cache_dir/stage.XXXXXX")
  trap 'rm -rf "$stage"' EXIT
  mkdir -p "$stage"/{bin,dev,proc,sys,modules}
  cp "$busybox" "$stage/bin/busybox"
  printf '%s\n' "$init_script" >"$stage/init"
  chmod 755 "$stage/init"
  : >"$stage/modules.order"
  for f in "${order[@]}"; do cp "$f" "$stage/modules/"; echo "${f##*/}" >>"$stage/modules.order"; done
  (cd "$stage" && find . -mindepth 1 | LC_ALL=C sort | cpio -o -H newc --quiet -R 0:0) >"$stage.cpio"
  rm -f "$cache_dir"/initramfs-*.cpio
  mv "$stage.cpio" "$initrd"
  rm -rf "$stage"; trap - EXIT
  echo "vm-run: built $initrd (${#order[@]} modules)" >&2
fi

# Boot image: the bzImage decompresses itself inside the VM, which under TCG costs about half the
# boot. The kernel has a PVH entry (CONFIG_PVH), so QEMU can start the uncompressed ELF directly:
# extract it once (XZ or gzip payload) and cache it; fall back to the bzImage if that fails.
boot_image=$kernel
vmlinux=$cache_dir/vmlinux-$kver-$(stat -L -c '%s-%Y' "$kernel")
if [[ ! -s "$vmlinux" && "${TELEOP_VM_NO_PVH:-0}" != 1 ]]; then
  rm -f "$cache_dir"/vmlinux-*
  tmp=$(mktemp "$cache_dir/vmlinux.XXXXXX")
  for magic in $'\xfd7zXZ\x00' $'\x1f\x8b\x08'; do
    off=$(LC_ALL=C grep -abo -m1 "$magic" "$kernel" 2>/dev/null | head -n 1 | cut -d: -f1 || true)
    [[ -n "$off" ]] || continue
    if [[ $magic == $'\x1f\x8b\x08' ]]; then dec=(gzip -dc); else dec=(xz -dc); fi
    tail -c +$((off + 1)) "$kernel" | "${dec[@]}" >"$tmp" 2>/dev/null || true
    # PVH entry point = ELF note XEN_ELFNOTE_PHYS32_ENTRY (type 0x12).
    if readelf -n "$tmp" 2>/dev/null | grep -q '0x00000012'; then chmod 644 "$tmp"; mv "$tmp" "$vmlinux"; break; fi
  done
  rm -f "$tmp"
fi
[[ -s "$vmlinux" && "${TELEOP_VM_NO_PVH:-0}" != 1 ]] && boot_image=$vmlinux

# The command file: cwd and environment of the caller, then the command itself.
rundir=$(mktemp -d /tmp/teleop-vm-run.XXXXXX)
trap 'rm -rf "$rundir"' EXIT
{
  echo 'export PATH="$PATH"'
  for n in $(compgen -e); do
    case "$n" in
      SSH_*|DBUS_*|XDG_RUNTIME_DIR|DISPLAY|WAYLAND_DISPLAY|TERM|SHLVL|_|OLDPWD|PWD) continue ;;
    esac
    printf 'export %s=%q\n' "$n" "${!n}"
  done
  echo 'export TERM=dumb PATH="$PATH:/usr/sbin:/sbin"'
  printf 'cd %q || exit 125\n' "$PWD"
  printf 'exec'; printf ' %q' "$@"; printf ' 2>&1\n'
} >"$rundir/cmd.sh"
chmod 755 "$rundir"

log_file=${log_file:-$cache_dir/console.log}
awk_line=(awk)
if awk -W version 2>&1 | grep -q mawk; then awk_line=(awk -W interactive); fi
start_ns=$(date +%s%N)
set +e
timeout --kill-after=5 "$timeout_s" "$qemu" \
  -machine pc -accel tcg,thread=multi -cpu max -smp 2 -m "$mem_mib" \
  -nodefaults -no-user-config -nographic -serial stdio -monitor none -no-reboot \
  -kernel "$boot_image" -initrd "$initrd" \
  -append "console=ttyS0 ${TELEOP_VM_KERNEL_LOG:-quiet loglevel=3} mitigations=off tsc=reliable no_timer_check panic=-1 teleop.run=$rundir/cmd.sh teleop.vcan=$vcans" \
  -virtfs local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap \
  </dev/null 2>&1 |
  # One line-by-line filter (tr and tee, and mawk without -W interactive, would hold the output back
  # in 4 KiB blocks): CR stripped, every line to the log, the command's lines (between the markers)
  # to stdout as they come.
  "${awk_line[@]}" -v logf="$log_file" -v stamp="$rundir/begin_ns" '
       { sub(/\r$/, ""); print > logf; fflush(logf) }
       on && (i = index($0, "TELEOP-VM-RESULT rc=")) { if (i > 1) print substr($0, 1, i - 1); on = 0 }
       on { print; fflush() }
       /TELEOP-VM-BEGIN$/ { on = 1; system("date +%s%N > " stamp) }'
qemu_rc=${PIPESTATUS[0]}
set -e
elapsed=$(( ($(date +%s%N) - start_ns) / 1000000 ))

result=$(sed -n 's/.*TELEOP-VM-RESULT rc=\([0-9]*\)$/\1/p' "$log_file" | tail -n 1)
if [[ -z "$result" ]]; then
  if ((qemu_rc == 124 || qemu_rc == 137)); then
    echo "vm-run: TIMEOUT: no result after ${timeout_s} s (--timeout); VM killed; console log: $log_file" >&2
    exit $RC_TIMEOUT
  fi
  echo "vm-run: FAIL: the VM ended (qemu exit $qemu_rc) without a result marker; console log ($log_file):" >&2
  tail -n 40 "$log_file" >&2
  exit $RC_VM
fi
if grep -q '^TELEOP-VM-SETUP-FAILED' "$log_file"; then
  echo "vm-run: FAIL: VM setup failed; console log ($log_file):" >&2
  tail -n 40 "$log_file" >&2
  exit $RC_VM
fi
boot_ms="?"
[[ -s "$rundir/begin_ns" ]] && boot_ms=$(( ($(cat "$rundir/begin_ns") - start_ns) / 1000000 ))
echo "vm-run: rc=$result; boot ${boot_ms} ms (QEMU start to command start), total ${elapsed} ms" >&2
exit "$result"

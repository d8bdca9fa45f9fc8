#!/usr/bin/env bash
# tests/vm/run.sh [GTEST_ARGS...] — hal's tests against real kernel drivers.
#
# Boots Debian's own 6.1 kernel under QEMU (software emulation unless KVM is
# proven to work) with a busybox initramfs that mounts the host's root
# read-only over 9p, and runs build/tests/vm_guest_tests in the guest against
# vivid (V4L2), vimc (libcamera) and gpio-sim (GPIO). The kernel, its headers
# and source are downloaded and unpacked under build/vm (never installed);
# gpio-sim and vimc, which Debian does not build, are compiled out of tree.
#
# Prints "SKIP: test-vm: REASON" and exits 0 when this machine cannot run it
# (no QEMU or busybox-static obtainable, no kernel package, no toolchain for
# the modules). Otherwise prints the guest's GoogleTest output, a closing
# "vm_guest_tests: N passed, N failed" line and the wall time, and exits
# non-zero when a test failed or the guest did not finish.
#
# Environment: VM_ACCEL=tcg|kvm|auto (default auto: KVM only when a probe
# boot with it completes), VM_TIMEOUT_S (default 900), VM_DIR, VM_INSTALL=0
# (never apt-get install missing packages), VM_GUEST_ENV (space-separated
# NAME=VALUE for the guest test binary, e.g. LIBCAMERA_LOG_LEVELS=*:DEBUG).
set -uo pipefail
source "$(dirname "$0")/common.sh"
t0=$(date +%s.%N)

# ---------------------------------------------------------------- host tools
# command -> Debian package
declare -A needs=(
  [qemu-system-x86_64]=qemu-system-x86 [cpio]=cpio [depmod]=kmod [make]=make [gcc-12]=gcc-12
  [flex]=flex [bison]=bison [bc]=bc [apt-get]=apt
)
missing=()
for tool in "${!needs[@]}"; do
  command -v "$tool" >/dev/null || missing+=("${needs[$tool]}")
done
[ -f /usr/include/gelf.h ] || missing+=(libelf-dev)
[ -f /usr/include/openssl/opensslv.h ] || missing+=(libssl-dev)
[ -x /bin/busybox ] && ! ldd /bin/busybox >/dev/null 2>&1 || missing+=(busybox-static)  # ldd fails on static
[ -x /lib/systemd/systemd-udevd ] || missing+=(udev)
[ -f /usr/lib/x86_64-linux-gnu/libcamera/ipa_vimc.so ] || missing+=(libcamera-ipa)
if [ "${#missing[@]}" -gt 0 ]; then
  [ "${VM_INSTALL:-1}" = 1 ] && [ "$(id -u)" = 0 ] || vm_skip "missing packages: ${missing[*]} (install them, or run as root)"
  vm_log "installing ${missing[*]}"
  if ! DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >"$VM_DIR.apt.log" 2>&1; then
    apt-get update -qq >/dev/null 2>&1
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >"$VM_DIR.apt.log" 2>&1 ||
      vm_skip "cannot install ${missing[*]} (see $VM_DIR.apt.log)"
  fi
fi
mkdir -p "$VM_DIR"

guest_bin=$REPO_ROOT/build/tests/vm_guest_tests
[ -x "$guest_bin" ] || { echo "test-vm: $guest_bin not built (make test-vm builds it)" >&2; exit 1; }

# ---------------------------------------------------------------- kernel, modules, initramfs
abi=$("$REPO_ROOT/tests/vm/fetch.sh")
case $? in
  0) ;;
  2) vm_skip "no Debian kernel package obtainable (linux-image-$VM_FLAVOUR)" ;;
  *) echo "test-vm: fetching the kernel failed" >&2; exit 1 ;;
esac
"$REPO_ROOT/tests/vm/build_modules.sh" "$abi"
case $? in
  0) ;;
  2) vm_skip "no toolchain to build the gpio-sim and vimc modules" ;;
  *) echo "test-vm: building the out-of-tree modules failed" >&2; exit 1 ;;
esac
"$REPO_ROOT/tests/vm/make_initramfs.sh" "$abi"
case $? in
  0) ;;
  2) vm_skip "no static busybox or cpio for the initramfs" ;;
  *) echo "test-vm: making the initramfs failed" >&2; exit 1 ;;
esac
t_prepared=$(date +%s.%N)

# ---------------------------------------------------------------- boot
vmlinuz=$VM_DIR/kernel/boot/vmlinuz-$abi
initrd=$VM_DIR/initramfs.cpio.gz
out=$VM_DIR/out
rm -rf "$out"
mkdir -p "$out"
: > "$out/args"
[ "$#" -eq 0 ] || printf '%s\n' "$@" > "$out/args"
printf '%s\n' ${VM_GUEST_ENV:-} > "$out/env"
# The guest tests run the real boothscand and boothscan: a copy taken now, so
# a rebuild on the host while the guest runs cannot swap them mid-test.
mkdir -p "$out/bin"
for b in boothscand boothscan; do
  [ -x "$REPO_ROOT/build/bin/$b" ] && cp "$REPO_ROOT/build/bin/$b" "$out/bin/"
done

# qemu_cmd ACCEL: the guest's command line. 2 GiB: libcamera and the test
# binary run from the host's root, whose page cache lives in guest memory.
qemu_cmd() {
  local accel=$1 cpu=max
  [ "$accel" = kvm ] && cpu=host
  echo qemu-system-x86_64 -accel "$accel" -cpu "$cpu" -m 2048 -smp 2 -M q35 -nodefaults -no-user-config \
    -display none -serial stdio -no-reboot -kernel "$vmlinuz" -initrd "$initrd" \
    -append "'console=ttyS0 quiet panic=-1'" \
    -virtfs local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap \
    -virtfs "local,path=$out,mount_tag=results,security_model=none"
}

# /dev/kvm can exist and still hang a stock kernel (nested virtualisation):
# trust it only after a bounded probe boot reaches the initramfs.
accel=${VM_ACCEL:-auto}
if [ "$accel" = auto ]; then
  accel=tcg
  if [ -r /dev/kvm ] && [ -w /dev/kvm ]; then
    probe=$(timeout 20 qemu-system-x86_64 -accel kvm -cpu host -m 512 -M q35 -nodefaults -no-user-config \
      -display none -serial stdio -no-reboot -kernel "$vmlinuz" -initrd "$initrd" \
      -append "console=ttyS0 quiet panic=-1 vm.probe" </dev/null 2>&1)
    if grep -q VM-KVM-OK <<<"$probe"; then accel=kvm; else vm_log "/dev/kvm did not boot the guest; using tcg"; fi
  fi
fi

vm_log "booting linux $abi under qemu ($accel); console log: $VM_DIR/console.log"
eval "timeout ${VM_TIMEOUT_S:-900} $(qemu_cmd "$accel")" </dev/null 2>&1 | tee "$VM_DIR/console.log"
qemu_rc=${PIPESTATUS[0]}
t_end=$(date +%s.%N)

# ---------------------------------------------------------------- results
rc=$(cat "$out/rc" 2>/dev/null)
log=$out/vm_guest_tests.log
passed=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" 2>/dev/null | tail -1)
failed=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*, listed below:/\1/p' "$log" 2>/dev/null | tail -1)
skipped=$(sed -n 's/^\[  SKIPPED \] \([0-9]*\) test.*, listed below:/\1/p' "$log" 2>/dev/null | tail -1)
wall() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
echo
echo "test-vm: wall time $(wall "$t0" "$t_end") s (preparing $(wall "$t0" "$t_prepared") s, guest $(wall "$t_prepared" "$t_end") s, accel $accel)"
if ! [[ "$rc" =~ ^[0-9]+$ ]]; then
  echo "test-vm: the guest did not finish (qemu exit $qemu_rc, guest status '${rc:-none}'): see $VM_DIR/console.log" >&2
  echo "vm_guest_tests: ${passed:-0} passed, $(( ${failed:-0} + 1 )) failed"
  exit 1
fi
# A crash leaves no summary: count the binary as one failure.
[ "$rc" -ne 0 ] && [ -z "$failed" ] && failed=1
echo "vm_guest_tests: ${passed:-0} passed, ${failed:-0} failed, ${skipped:-0} skipped"
exit "$rc"

# tests/vm/common.sh — shared settings of the VM test scripts (sourced, not run).
#
# Everything the VM test fetches or builds lives under $VM_DIR (default
# build/vm, relative to the repository root); nothing is installed into the
# host's /boot or /lib/modules.
#   $VM_DIR/deb/       the downloaded .deb files
#   $VM_DIR/kernel/    image, headers and kbuild unpacked with dpkg -x
#   $VM_DIR/src/       the few kernel source files the out-of-tree modules need
#   $VM_DIR/modules/   gpio-sim and vimc build trees
#   $VM_DIR/initramfs/ the busybox initramfs tree (initramfs.cpio.gz beside it)
#   $VM_DIR/out/       results written by the guest (shared read-write over 9p)

REPO_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
VM_DIR=${VM_DIR:-$REPO_ROOT/build/vm}
# The kernel flavour: Debian's generic one has vivid; the cloud one has no media drivers.
VM_FLAVOUR=${VM_FLAVOUR:-amd64}

# A machine that cannot run the VM test is not a failure of the code under test.
vm_skip() {
  echo "SKIP: test-vm: $*"
  exit 0
}

vm_log() {
  echo "test-vm: $*" >&2
}

# The kernel ABI name ("6.1.0-58-amd64") of the meta package's current
# dependency, or nothing when the package index does not know it.
vm_kernel_abi() {
  { apt-cache depends "linux-image-$VM_FLAVOUR" 2>/dev/null |
    sed -n "s/^ *Depends: linux-image-\([0-9][^ ]*-$VM_FLAVOUR\)\$/\1/p" | head -1; } || true
}

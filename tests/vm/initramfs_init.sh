#!/bin/sh
# tests/vm/initramfs_init.sh — /init of the guest's busybox initramfs.
#
# Loads the modules of /modules/load in order (9p first, then the drivers
# under test), mounts the host's root read-only over 9p (virtio tag
# "hostroot"), moves /dev, /proc and /sys into it and switch_roots to the
# repository's tests/vm/guest_init.sh there. Any failure powers off with a
# "VM-GUEST-RC: init-failed" line on the console.
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
. /vm.conf
# tests/vm/run.sh's probe of whether KVM boots this kernel at all.
case " $(cat /proc/cmdline) " in
  *" vm.probe "*) echo VM-KVM-OK; poweroff -f ;;
esac

fail() {
  echo "VM-INIT: $*"
  echo "VM-GUEST-RC: init-failed"
  poweroff -f
}

while read -r file args; do
  # shellcheck disable=SC2086 # module parameters are separate words
  insmod "/modules/$file" $args || fail "insmod $file $args failed"
done < /modules/load

# cache=loose: the host's files do not change during the run, and every
# uncached lookup costs a round trip through the emulated virtio queue.
mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=262144,cache=loose hostroot /newroot ||
  fail "cannot mount the host root over 9p"
[ -x "/newroot$REPO_ROOT/tests/vm/guest_init.sh" ] || fail "$REPO_ROOT/tests/vm/guest_init.sh not found on the host root"
mount --move /dev /newroot/dev
mount --move /proc /newroot/proc
mount --move /sys /newroot/sys
exec switch_root /newroot /bin/bash "$REPO_ROOT/tests/vm/guest_init.sh" "$REPO_ROOT"

#!/usr/bin/env bash
# tests/vm/make_initramfs.sh ABI — the guest's initramfs: a static busybox,
# tests/vm/initramfs_init.sh as /init, and the kernel modules the guest needs
# (9p over virtio to reach the host's root, the drivers under test) with a
# load list in dependency order. Writes $VM_DIR/initramfs.cpio.gz.
# Exit 2 when busybox-static or cpio is missing (the caller skips).
set -euo pipefail
source "$(dirname "$0")/common.sh"

abi=$1
kernel_dir=$VM_DIR/kernel
tree=$VM_DIR/initramfs
busybox=/bin/busybox
# ldd fails on a static executable.
[ -x "$busybox" ] && ! ldd "$busybox" >/dev/null 2>&1 ||
  { vm_log "no static busybox at $busybox (package busybox-static)"; exit 2; }
command -v cpio >/dev/null || { vm_log "missing tool: cpio"; exit 2; }

rm -rf "$tree"
mkdir -p "$tree"/{bin,dev,proc,sys,newroot,modules}
cp "$busybox" "$tree/bin/busybox"
# `busybox --list` names busybox itself: a link onto itself would loop.
for applet in $("$busybox" --list); do
  [ "$applet" = busybox ] || ln -s busybox "$tree/bin/$applet"
done
cp "$REPO_ROOT/tests/vm/initramfs_init.sh" "$tree/init"
chmod 0755 "$tree/init"
# Where the guest finds the repository on the shared host root.
printf 'REPO_ROOT=%q\n' "$REPO_ROOT" > "$tree/vm.conf"

# Module parameters: two vivid instances, each a single video capture node
# (node_types bit 0); the rest default.
declare -A params=(
  [vivid]="n_devs=2 node_types=0x1,0x1"
)
: > "$tree/modules/load"
declare -A seen=()
n=0
for module in virtio_pci 9pnet_virtio 9p configfs vivid vimc gpio-sim; do
  while read -r verb path _; do
    [ "$verb" = insmod ] || continue
    name=$(basename "$path" .ko)
    [ -n "${seen[$name]:-}" ] && continue
    seen[$name]=1
    n=$((n + 1))
    file=$(printf '%02d-%s.ko' "$n" "$name")
    cp "$path" "$tree/modules/$file"
    key=${name//-/_}
    echo "$file ${params[$key]:-}" >> "$tree/modules/load"
  done < <(modprobe -S "$abi" -d "$kernel_dir" --show-depends "$module")
done
grep -q 'vivid.ko' "$tree/modules/load" || { vm_log "vivid.ko not found in linux-image-$abi"; exit 1; }

(cd "$tree" && find . -print0 | cpio --null -o -H newc --quiet) | gzip -1 > "$VM_DIR/initramfs.cpio.gz"

#!/usr/bin/env bash
# tests/vm/fetch.sh — downloads Debian's kernel image, its headers and its
# source package and unpacks them under $VM_DIR with dpkg -x (never
# installed). Prints the kernel ABI name on success. Exit 2 when the package
# index has no such kernel (the caller skips), 1 on any other failure.
set -euo pipefail
source "$(dirname "$0")/common.sh"

abi=$(vm_kernel_abi)
if [ -z "$abi" ]; then
  vm_log "linux-image-$VM_FLAVOUR unknown to apt; running apt-get update once"
  apt-get update -qq >&2 || true
  abi=$(vm_kernel_abi)
fi
[ -n "$abi" ] || { vm_log "no linux-image-$VM_FLAVOUR in the package index"; exit 2; }

kernel_dir=$VM_DIR/kernel
stamp=$kernel_dir/.unpacked-$abi
if [ -f "$stamp" ]; then
  echo "$abi"
  exit 0
fi

version=$(apt-cache show "linux-image-$abi" | sed -n 's/^Version: //p' | head -1 || true)
common=$(apt-cache depends "linux-headers-$abi" | sed -n 's/^ *Depends: \(linux-headers-[^ ]*-common\)$/\1/p' | head -1 || true)
kbuild=$(apt-cache depends "linux-headers-$abi" | sed -n 's/^ *Depends: \(linux-kbuild-[^ ]*\)$/\1/p' | head -1 || true)
series=${abi%%.0-*}            # "6.1"
source_pkg=linux-source-$series
[ -n "$version" ] && [ -n "$common" ] && [ -n "$kbuild" ] ||
  { vm_log "cannot resolve the headers of linux-image-$abi"; exit 2; }

mkdir -p "$VM_DIR/deb"
rm -f "$VM_DIR"/deb/*.deb
vm_log "downloading linux-image-$abi $version, its headers and $source_pkg"
# apt's sandbox user cannot write into an arbitrary build folder; download in a
# temporary folder it can, then move.
tmp=$(mktemp -d)
chmod 0777 "$tmp"
(cd "$tmp" && apt-get download -q "linux-image-$abi=$version" "linux-headers-$abi=$version" \
  "$common=$version" "$kbuild=$version" "$source_pkg=$version" >&2) ||
  { rm -rf "$tmp"; vm_log "apt-get download failed"; exit 2; }
mv "$tmp"/*.deb "$VM_DIR/deb/"
rm -rf "$tmp"

rm -rf "$kernel_dir" "$VM_DIR/src"
mkdir -p "$kernel_dir" "$VM_DIR/src"
for deb in "$VM_DIR"/deb/linux-image-* "$VM_DIR"/deb/linux-headers-* "$VM_DIR"/deb/linux-kbuild-*; do
  dpkg -x "$deb" "$kernel_dir"
done
# The headers' Makefile includes the common headers by their installed path;
# point it at the unpacked copy.
headers=$kernel_dir/usr/src/linux-headers-$abi
sed -i "s|^include /usr/src/|include $kernel_dir/usr/src/|" "$headers/Makefile"

# Only the files the two out-of-tree modules are built from (see build_modules.sh).
dpkg -x "$VM_DIR"/deb/"$source_pkg"_*.deb "$VM_DIR/src/pkg"
tar -xJf "$VM_DIR/src/pkg/usr/src/$source_pkg.tar.xz" -C "$VM_DIR/src" --strip-components=1 \
  "$source_pkg/drivers/media/test-drivers/vimc" "$source_pkg/drivers/gpio/gpio-sim.c" \
  "$source_pkg/drivers/gpio/gpiolib.h" "$source_pkg/kernel/irq/irq_sim.c"
rm -rf "$VM_DIR/src/pkg"
# Everything is unpacked; the stamp stands for the .debs from now on.
rm -rf "$VM_DIR/deb"
touch "$stamp"
echo "$abi"

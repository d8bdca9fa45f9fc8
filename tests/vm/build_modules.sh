#!/usr/bin/env bash
# tests/vm/build_modules.sh ABI — builds the two drivers Debian's kernel
# lacks (CONFIG_GPIO_SIM and CONFIG_VIDEO_VIMC are not set) as out-of-tree
# modules against the unpacked headers, from the matching kernel source, and
# lays them with Debian's modules under $VM_DIR/kernel/lib/modules/ABI/extra,
# then runs depmod on that tree (-b: the host's /lib/modules is untouched).
# Exit 2 when the toolchain is missing (the caller skips), 1 when a build fails.
set -euo pipefail
source "$(dirname "$0")/common.sh"

abi=$1
kernel_dir=$VM_DIR/kernel
headers=$kernel_dir/usr/src/linux-headers-$abi
moddir=$kernel_dir/lib/modules/$abi
src=$VM_DIR/src
out=$VM_DIR/modules

# The headers name their compiler (gcc-12 for Debian 12's kernel).
cc=$(sed -n 's/^CC = .*)\(gcc-[0-9]*\)$/\1/p' "$headers/.kernelvariables")
for tool in make "${cc:-gcc}" flex bison bc depmod; do
  command -v "$tool" >/dev/null || { vm_log "missing tool: $tool"; exit 2; }
done
[ -f /usr/include/libelf.h ] || [ -f /usr/include/gelf.h ] || { vm_log "missing libelf headers"; exit 2; }

stamp=$out/.built-$abi
if [ -f "$stamp" ] && [ -f "$moddir/extra/gpio-sim.ko" ] && [ -f "$moddir/extra/vimc.ko" ]; then
  exit 0
fi
rm -rf "$out"
mkdir -p "$out/gpio-sim" "$out/vimc" "$moddir/extra"

# gpio-sim needs the interrupt simulator (CONFIG_IRQ_SIM, not set either):
# link irq_sim.c into the same module. Its one call of an unexported function,
# handle_simple_irq(irq_to_desc(irq)), becomes generic_handle_irq(irq), which
# runs the same flow handler through the exported path.
cp "$src/drivers/gpio/gpio-sim.c" "$src/drivers/gpio/gpiolib.h" "$out/gpio-sim/"
sed 's/handle_simple_irq(irq_to_desc(\([a-z_]*\)))/generic_handle_irq(\1)/' \
  "$src/kernel/irq/irq_sim.c" > "$out/gpio-sim/irq_sim.c"
grep -q 'generic_handle_irq(' "$out/gpio-sim/irq_sim.c" ||
  { vm_log "irq_sim.c: the expected handle_simple_irq call was not found"; exit 1; }
cat > "$out/gpio-sim/Kbuild" <<'KBUILD'
obj-m += gpio-sim.o
gpio-sim-y := gpio-sim-main.o irq_sim.o
KBUILD
mv "$out/gpio-sim/gpio-sim.c" "$out/gpio-sim/gpio-sim-main.c"

cp "$src"/drivers/media/test-drivers/vimc/*.[ch] "$src/drivers/media/test-drivers/vimc/Makefile" "$out/vimc/"

jobs=$(nproc 2>/dev/null || echo 2)
for m in gpio-sim vimc; do
  vm_log "building $m.ko against linux-headers-$abi"
  if ! make -s -C "$headers" M="$out/$m" CONFIG_VIDEO_VIMC=m -j"$jobs" modules >"$out/$m.log" 2>&1; then
    tail -20 "$out/$m.log" >&2
    vm_log "$m: module build failed (log: $out/$m.log)"
    exit 1
  fi
  cp "$out/$m/$m.ko" "$moddir/extra/"
done
depmod -b "$kernel_dir" "$abi"
touch "$stamp"

#!/usr/bin/env bash
# make insn-arm64: how many instructions the core takes for one scan, counted
# under QEMU (user mode) by tools/bench/qemu_insn_count.c, for the arm64 build
# and, with the same plugin and method, for the host's x86-64 build. QEMU's
# time says nothing about a Raspberry Pi, so only counts are printed.
#   1. boothscan synth -o REC (host build; the same bytes on every machine)
#   2. boothscan reconstruct REC -o OUT --threads 0 under qemu-aarch64 and
#      qemu-x86_64 (OpenCV on the calling thread: worker threads would add
#      their spinning and scheduling to the count, and one thread makes the
#      two counts comparable)
#   3. the start-up alone (boothscan reconstruct --help), to subtract
#   4. every file the two scans wrote but scan.json compared (arm64 = x86-64)
# Usage: tools/insn_count.sh HOST_BUILD ARM64_BUILD
# Needs qemu-user (the dynamically linked qemu; the static one loads no plugins).
set -euo pipefail
host_build=${1:-build} arm_build=${2:-build/arm64}
for q in qemu-aarch64 qemu-x86_64; do
  command -v "$q" >/dev/null || { echo "insn: $q not found: apt-get install qemu-user" >&2; exit 1; }
done
plugin="$arm_build/qemu/qemu_insn_count.so"
mkdir -p "$(dirname "$plugin")"
if [ ! -f "$plugin" ] || [ tools/bench/qemu_insn_count.c -nt "$plugin" ]; then
  cc -O2 -shared -fPIC -fvisibility=hidden -Wall -Wextra -o "$plugin" tools/bench/qemu_insn_count.c
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/boothscan-insn-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
"$host_build/bin/boothscan" synth -o "$tmp/rec" >/dev/null

count() {  # count LOG QEMU ARGS...: runs under QEMU with the plugin, prints the count
  local log=$1; shift
  local q=$1; shift
  "$q" -plugin "$plugin" "$@" >"$log" 2>&1 || { cat "$log" >&2; return 1; }
  sed -n 's/^insn_count: \([0-9]*\) guest instructions$/\1/p' "$log" | tail -1
}
arm=(qemu-aarch64 "$arm_build/bin/boothscan")  # no -L: see QEMU_ARM64 in the Makefile
x86=(qemu-x86_64 "$host_build/bin/boothscan")

start=$(date +%s.%N)
arm_total=$(count "$tmp/arm.log" "${arm[@]}" reconstruct "$tmp/rec" -o "$tmp/out-arm64" --threads 0)
arm_s=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN{print b - a}')
arm_base=$(count "$tmp/arm-help.log" "${arm[@]}" reconstruct --help)
x86_total=$(count "$tmp/x86.log" "${x86[@]}" reconstruct "$tmp/rec" -o "$tmp/out-x86" --threads 0)
x86_base=$(count "$tmp/x86-help.log" "${x86[@]}" reconstruct --help)

printf 'insn: boothscan reconstruct of the demo recording (synth defaults: arm-across, 30 frames 640x480)\n'
printf 'insn: %-8s %15s total %15s start-up %15s reconstruct\n' arm64 "$arm_total" "$arm_base" $((arm_total - arm_base))
printf 'insn: %-8s %15s total %15s start-up %15s reconstruct\n' x86-64 "$x86_total" "$x86_base" $((x86_total - x86_base))
printf 'insn: (qemu-aarch64 took %.1f s of wall time: emulation, not a measure of anything)\n' "$arm_s"

# Every file the scan wrote must be the same bytes, scan.json aside (it
# carries stage times).
same=1
files=$(cd "$tmp/out-arm64" && ls | grep -v '^scan\.json$')
[ "$files" = "$(cd "$tmp/out-x86" && ls | grep -v '^scan\.json$')" ] ||
  { echo "insn: the two scans wrote different files" >&2; same=0; }
for f in $files; do
  cmp -s "$tmp/out-arm64/$f" "$tmp/out-x86/$f" || { echo "insn: $f differs between arm64 and x86-64" >&2; same=0; }
done
if [ "$same" -eq 1 ]; then echo "insn: identical on arm64 and x86-64:" $files; fi
[ "$same" -eq 1 ]

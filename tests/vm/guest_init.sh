#!/bin/bash
# tests/vm/guest_init.sh REPO_ROOT — PID 1 of the guest after switch_root
# onto the host's root (read-only over 9p).
#
# Gives the guest a writable /run (with /run/tmp as TMPDIR; /tmp is left
# alone, since the repository under test may live there on the shared host
# root), mounts the results share (virtio tag "results", read-write) at
# /run/vm-out, configfs, starts udevd (libcamera
# finds cameras only through udev's database), then runs
# build/tests/vm_guest_tests with the arguments in /run/vm-out/args (and the
# environment in /run/vm-out/env) and
# writes its exit code to /run/vm-out/rc. Always powers the guest off.
repo=$1
export PATH=/usr/sbin:/usr/bin:/sbin:/bin
export HOME=/run/tmp TMPDIR=/run/tmp LANG=C.UTF-8

finish() {
  echo "VM-GUEST-RC: $1"
  echo "$1" > /run/vm-out/rc 2>/dev/null
  sync
  umount /run/vm-out 2>/dev/null
  /bin/busybox poweroff -f
  echo o > /proc/sysrq-trigger
}

mount -t tmpfs -o mode=0755 tmpfs /run
mkdir -p /run/vm-out /run/tmp /dev/pts /dev/shm
chmod 1777 /run/tmp
mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 results /run/vm-out || finish setup-failed
mount -t configfs configfs /sys/kernel/config || finish setup-failed
mount -t devpts devpts /dev/pts
mount -t tmpfs tmpfs /dev/shm

echo "VM-GUEST: kernel $(uname -r), $(nproc) CPUs"
start_s=$(date +%s)
/lib/systemd/systemd-udevd --daemon --resolve-names=never 2>/dev/null || finish udevd-failed
# Only what libcamera looks up: media devices and their video/subdev nodes.
udevadm trigger --type=subsystems --action=add --subsystem-match=media --subsystem-match=video4linux
udevadm trigger --type=devices --action=add --subsystem-match=media --subsystem-match=video4linux
# settle can return before udevd watches its queue; libcamera then finds
# media devices whose video nodes udev has not processed and defers them.
# Wait until every media and video node has its udev database entry.
for _ in $(seq 120); do
  udevadm settle --timeout=60 2>/dev/null
  pending=0
  for node in /dev/media* /dev/video* /dev/v4l-subdev*; do
    [ -c "$node" ] || continue
    dev=$(stat -c '%t %T' "$node")
    [ -f "/run/udev/data/c$((16#${dev% *})):$((16#${dev#* }))" ] || pending=$((pending + 1))
  done
  [ "$pending" -eq 0 ] && break
  sleep 1
done
echo "VM-GUEST: udev settled in $(( $(date +%s) - start_s )) s ($pending nodes unprocessed)"

shopt -s nullglob
echo "VM-GUEST: devices:" /dev/video* /dev/media* /dev/v4l-subdev*
shopt -u nullglob

args=()
if [ -f /run/vm-out/args ]; then
  mapfile -t args < /run/vm-out/args
fi
cd /run/tmp || finish setup-failed
# run.sh's snapshot of build/bin (boothscand, boothscan) for the daemon tests.
[ -d /run/vm-out/bin ] && export BOOTHSCAN_BIN_DIR=/run/vm-out/bin
# libcamera logs every pipeline step at INFO; keep warnings and errors.
export LIBCAMERA_LOG_LEVELS='*:WARN'
# run.sh's VM_GUEST_ENV, one NAME=VALUE a line (e.g. LIBCAMERA_LOG_LEVELS=*:DEBUG).
if [ -f /run/vm-out/env ]; then
  while IFS= read -r assignment; do
    [ -n "$assignment" ] && export "$assignment"
  done < /run/vm-out/env
fi
"$repo/build/tests/vm_guest_tests" --gtest_color=no --gtest_output=xml:/run/vm-out/vm_guest_tests.xml "${args[@]}" \
  2>&1 | tee /run/vm-out/vm_guest_tests.log
finish "${PIPESTATUS[0]}"

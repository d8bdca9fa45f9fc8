#!/usr/bin/env bash
# Checks the files of systemd/ with systemd's own tools, offline:
#   systemd-analyze verify        boothscand.service + boothscan.socket
#   systemd-analyze security      exposure score of boothscand.service (must be <= 3.0)
#   systemd-sysusers --root       creates the user and group in a scratch root
#   systemd-tmpfiles --root       creates the directories there, owned by that user
#   udevadm verify                the rules file (systemd >= 253 only; else skipped)
# Usage: tests/system/systemd_units_test.sh [BUILD_DIR]   (default build)
# verify needs ExecStart's binary to exist: the units are checked in a temporary
# copy whose ExecStart names BUILD_DIR/bin/boothscand, or /bin/true when that
# is not built (said in the output). Exit status: 0 all passed, 1 a check
# failed, 77 systemd-analyze is not installed (skip).
set -uo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-build}
case "$build" in /*) ;; *) build="$here/$build" ;; esac
threshold=${EXPOSURE_THRESHOLD:-30}   # exposure x 10, as systemd-analyze compares it

command -v systemd-analyze >/dev/null || { echo "SKIP: systemd-analyze not installed (package systemd)"; exit 77; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/boothscan-units-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
failed=0
check() {  # check NAME CMD...: runs CMD, prints its output, records failure
  local name=$1; shift
  local out rc
  out=$("$@" 2>&1); rc=$?
  [ -n "$out" ] && printf '%s\n' "$out" | sed 's/^/    /'
  if [ "$rc" -eq 0 ]; then echo "ok   $name"; else echo "FAIL $name (exit $rc)"; failed=1; fi
  return "$rc"
}

binary="$build/bin/boothscand"
if [ -x "$binary" ]; then
  echo "ExecStart in the copy: $binary"
else
  echo "ExecStart in the copy: /bin/true ($binary is not built yet)"
  binary=/bin/true
fi
mkdir -p "$tmp/units"
for u in boothscand.service boothscan.socket; do
  sed "s|^ExecStart=/usr/bin/boothscand |ExecStart=$binary |" "$here/systemd/$u" > "$tmp/units/$u"
done
grep -q "^ExecStart=$binary " "$tmp/units/boothscand.service" || { echo "FAIL: ExecStart not substituted"; exit 1; }

# verify exits 0 on some problems (unknown keys only warn): any line naming
# our units counts as a failure too.
verify() {
  local out rc
  out=$(cd "$tmp/units" && systemd-analyze verify --man=no ./boothscand.service ./boothscan.socket 2>&1); rc=$?
  [ -n "$out" ] && printf '%s\n' "$out"
  [ "$rc" -eq 0 ] || return "$rc"
  ! printf '%s\n' "$out" | grep -E 'boothscan(d\.service|\.socket)' >/dev/null
}
check "systemd-analyze verify boothscand.service boothscan.socket" verify

security() {
  local out rc
  out=$(systemd-analyze security --offline=yes --threshold="$threshold" "$tmp/units/boothscand.service" 2>&1); rc=$?
  printf '%s\n' "$out" | grep -E '^(→|->) Overall exposure level' || printf '%s\n' "$out" | tail -3
  [ -n "${VERBOSE:-}" ] && printf '%s\n' "$out"
  return "$rc"
}
check "systemd-analyze security --offline=yes --threshold=$threshold" security

root="$tmp/root"
mkdir -p "$root/etc" "$root/run" "$root/var/lib"
# The video group exists on every Debian system; sysusers only adds members.
echo "video:x:44:" > "$root/etc/group"
: > "$root/etc/passwd"
check "systemd-sysusers --root (user and group boothscan)" \
  systemd-sysusers --root="$root" "$here/systemd/sysusers.d/boothscan.conf"
users() {
  grep -q '^boothscan:' "$root/etc/passwd" && grep -q '^boothscan:' "$root/etc/group" &&
    grep -Eq '^video:x:44:(.*,)?boothscan(,|$)' "$root/etc/group"
}
check "user boothscan exists and is in group video" users

check "systemd-tmpfiles --root --create" \
  systemd-tmpfiles --root="$root" --create "$here/systemd/tmpfiles.d/boothscan.conf"
owners() {
  local uid gid d
  uid=$(awk -F: '$1=="boothscan"{print $3}' "$root/etc/passwd")
  gid=$(awk -F: '$1=="boothscan"{print $3}' "$root/etc/group")
  for d in run/boothscan var/lib/boothscan var/lib/boothscan/scans; do
    [ "$(stat -c '%u:%g %a' "$root/$d")" = "$uid:$gid 750" ] ||
      { echo "$d: $(stat -c '%u:%g %a' "$root/$d"), expected $uid:$gid 750"; return 1; }
  done
}
check "directories owned by boothscan:boothscan, mode 0750" owners

if udevadm verify --help >/dev/null 2>&1; then
  check "udevadm verify 60-boothscan.rules" udevadm verify "$here/systemd/udev/60-boothscan.rules"
else
  echo "skip udevadm verify (needs systemd >= 253; this is $(systemd-analyze --version | head -1))"
fi

[ "$failed" -eq 0 ] && echo "systemd units: all checks passed"
exit "$failed"

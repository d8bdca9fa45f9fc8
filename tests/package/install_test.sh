#!/usr/bin/env bash
# Installs boothscan_*.deb into a scratch root with dpkg itself and checks it:
#   - dpkg --root=R --force-script-chrootless -i: the maintainer scripts run on
#     this system with DPKG_ROOT=R (a minimal root has no /bin/sh to chroot
#     into), so postinst must create the user and directories inside R only;
#   - every file where it belongs, the config registered as a conffile;
#   - user boothscan and /var/lib/boothscan/scans created by postinst;
#   - systemd-analyze verify --root=R on the installed units (ExecStart must
#     exist inside R);
#   - the installed boothscand --check-config on the installed config;
#   - remove keeps the config and the scans, purge drops the config only.
# The package's Depends are not installed in R (--force-depends): the
# binaries run with this system's libraries, so the package must be for this
# machine's architecture. Usage: tests/package/install_test.sh PACKAGE.deb
# Exit status 0 all passed, 1 a check failed, 77 a tool is missing (skip).
set -uo pipefail
deb=${1:?usage: install_test.sh PACKAGE.deb}
[ -f "$deb" ] || { echo "FAIL: $deb not found (make deb)"; exit 1; }
deb=$(realpath "$deb")
for tool in dpkg systemd-analyze systemd-sysusers systemd-tmpfiles; do
  command -v "$tool" >/dev/null || { echo "SKIP: $tool not installed"; exit 77; }
done
[ "$(id -u)" -eq 0 ] || { echo "SKIP: dpkg --root needs root (to own the installed files)"; exit 77; }
arch=$(dpkg-deb -f "$deb" Architecture)
[ "$arch" = "$(dpkg --print-architecture)" ] ||
  { echo "SKIP: $deb is for $arch, this machine is $(dpkg --print-architecture)"; exit 77; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/boothscan-pkg-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
root="$tmp/root"
failed=0
check() {  # check NAME CMD...: runs CMD, prints its output indented, records failure
  local name=$1; shift
  local out rc
  out=$("$@" 2>&1); rc=$?
  [ -n "$out" ] && printf '%s\n' "$out" | sed 's/^/    /'
  if [ "$rc" -eq 0 ]; then echo "ok   $name"; else echo "FAIL $name (exit $rc)"; failed=1; fi
  return "$rc"
}

# The smallest root dpkg accepts: its database, and the groups a Debian
# system has (sysusers adds boothscan to video).
mkdir -p "$root/var/lib/dpkg/info" "$root/var/lib/dpkg/updates" "$root/etc" "$root/run" "$root/var/lib"
: > "$root/var/lib/dpkg/status"
: > "$root/var/lib/dpkg/available"
printf 'root:x:0:0:root:/root:/bin/sh\n' > "$root/etc/passwd"
printf 'root:x:0:\nvideo:x:44:\n' > "$root/etc/group"
# systemd-analyze verify --root resolves the units' dependencies
# (sysinit.target, ...) and ExecReload's /bin/kill inside the root: give it
# the unit files of this system's systemd package and procps's kill, which
# the package's Depends bring on a real system. /lib is /usr/lib as on Debian 12.
ln -s usr/lib "$root/lib"
ln -s usr/bin "$root/bin"
mkdir -p "$root/usr/lib/systemd/system" "$root/usr/bin"
dpkg -L systemd | grep -E '^/(usr/)?lib/systemd/system/[^/]+$' | sed 's|^/lib/|/usr/lib/|' | sort -u |
  while read -r f; do [ -e "$f" ] || [ -L "$f" ] && cp -a "$f" "$root$f"; done
cp -a /usr/bin/kill "$root/usr/bin/kill"
dpkg_r() { dpkg --root="$root" --force-script-chrootless --force-depends --log=/dev/null "$@"; }

host_users=$(cat /etc/passwd /etc/group | md5sum)
check "dpkg --root -i $(basename "$deb")" dpkg_r -i "$deb" || { echo "package tests: install failed"; exit 1; }

placement() {
  local f bad=0
  for f in /usr/bin/boothscan /usr/bin/boothscand; do
    [ -x "$root$f" ] || { echo "missing or not executable: $f"; bad=1; }
  done
  for f in /usr/lib/systemd/system/boothscand.service /usr/lib/systemd/system/boothscan.socket \
           /usr/lib/sysusers.d/boothscan.conf /usr/lib/tmpfiles.d/boothscan.conf \
           /usr/lib/udev/rules.d/60-boothscan.rules /etc/boothscan/boothscan.toml \
           /usr/share/man/man1/boothscan.1.gz /usr/share/man/man8/boothscand.8.gz \
           /usr/share/doc/boothscan/copyright /usr/share/doc/boothscan/changelog.gz; do
    [ -f "$root$f" ] || { echo "missing: $f"; bad=1; }
    dpkg-query --root="$root" -S "$f" >/dev/null 2>&1 || { echo "not owned by the package: $f"; bad=1; }
  done
  [ "$(stat -c '%U:%G %a' "$root/etc/boothscan/boothscan.toml")" = "root:root 644" ] ||
    { echo "boothscan.toml: $(stat -c '%U:%G %a' "$root/etc/boothscan/boothscan.toml"), expected root:root 644"; bad=1; }
  dpkg-query --root="$root" -W -f='${Conffiles}\n' boothscan | grep -q '^ /etc/boothscan/boothscan.toml ' ||
    { echo "/etc/boothscan/boothscan.toml is not a conffile"; bad=1; }
  return "$bad"
}
check "files in place, owned by the package, config is a conffile" placement

user_and_dirs() {
  local uid gid d
  uid=$(awk -F: '$1=="boothscan"{print $3}' "$root/etc/passwd")
  gid=$(awk -F: '$1=="boothscan"{print $3}' "$root/etc/group")
  [ -n "$uid" ] && [ -n "$gid" ] || { echo "no user/group boothscan in the root"; return 1; }
  grep -Eq '^video:x:44:(.*,)?boothscan(,|$)' "$root/etc/group" || { echo "boothscan not in group video"; return 1; }
  for d in var/lib/boothscan var/lib/boothscan/scans; do
    [ "$(stat -c '%u:%g %a' "$root/$d")" = "$uid:$gid 750" ] ||
      { echo "$d: $(stat -c '%u:%g %a' "$root/$d" 2>&1), expected $uid:$gid 750"; return 1; }
  done
}
check "postinst: user boothscan (in video) and /var/lib/boothscan/scans 0750" user_and_dirs
host_untouched() { [ "$(cat /etc/passwd /etc/group | md5sum)" = "$host_users" ] || { echo "postinst changed this system's /etc/passwd or /etc/group"; return 1; }; }
check "postinst left this system's users alone (DPKG_ROOT honoured)" host_untouched

# No line may name our units: verify only warns on some problems.
verify() {
  local out rc
  out=$(systemd-analyze verify --man=no --root="$root" boothscand.service boothscan.socket 2>&1); rc=$?
  [ -n "$out" ] && printf '%s\n' "$out"
  [ "$rc" -eq 0 ] || return "$rc"
  ! printf '%s\n' "$out" | grep -E 'boothscan(d\.service|\.socket)' >/dev/null
}
check "systemd-analyze verify --root (installed units, ExecStart in the root)" verify

check "installed boothscand --check-config /etc/boothscan/boothscan.toml" \
  "$root/usr/bin/boothscand" --check-config "$root/etc/boothscan/boothscan.toml"
replay_path() {
  "$root/usr/bin/boothscand" --check-config "$root/etc/boothscan/boothscan.toml" 2>&1 |
    grep -E '^recording = "/var/lib/boothscan/demo-recording"$'
}
check "installed config replays /var/lib/boothscan/demo-recording" replay_path

echo "a scan" > "$root/var/lib/boothscan/scans/marker"
check "dpkg --root -r boothscan" dpkg_r -r boothscan
after_remove() {
  [ -f "$root/var/lib/boothscan/scans/marker" ] || { echo "remove deleted the scans"; return 1; }
  [ -f "$root/etc/boothscan/boothscan.toml" ] || { echo "remove deleted the conffile"; return 1; }
  [ ! -e "$root/usr/bin/boothscand" ] || { echo "remove left /usr/bin/boothscand"; return 1; }
}
check "remove keeps the scans and the conffile, drops the binaries" after_remove
check "dpkg --root -P boothscan" dpkg_r -P boothscan
after_purge() {
  [ -f "$root/var/lib/boothscan/scans/marker" ] || { echo "purge deleted the scans"; return 1; }
  [ ! -e "$root/etc/boothscan/boothscan.toml" ] || { echo "purge left the conffile"; return 1; }
}
check "purge keeps the scans, drops the conffile" after_purge

[ "$failed" -eq 0 ] && echo "package tests: all checks passed"
exit "$failed"

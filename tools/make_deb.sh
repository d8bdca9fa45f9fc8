#!/usr/bin/env bash
# Builds the binary package boothscan_VERSION_ARCH.deb with dpkg-deb from an
# already built tree (make deb). Usage:
#   tools/make_deb.sh BUILD_DIR ARCH VERSION OUT.deb [CROSS_PREFIX]
# dpkg-deb rather than dpkg-buildpackage: the arm64 package is cross-built
# with libraries (OpenCV's three modules, OpenMesh's runtime) whose arm64 -dev
# packages cannot be installed here, so a debian/ build with Build-Depends
# could not be satisfied for arm64; the Makefile already builds both.
# Depends: is computed by dpkg-shlibdeps from the binaries, plus systemd
# (systemd-sysusers in postinst, and the units).
set -euo pipefail
build=$1 arch=$2 version=$3 out=$4 cross=${5:-}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
pkg=packaging/deb

for b in "$build/bin/boothscan" "$build/bin/boothscand"; do
  [ -x "$b" ] || { echo "make_deb: $b is not built" >&2; exit 1; }
done
changelog_version=$(sed -n '1s/^boothscan (\([^)]*\)).*/\1/p' "$pkg/changelog")
[ "$changelog_version" = "$version" ] ||
  { echo "make_deb: $pkg/changelog starts with version '$changelog_version', VERSION is '$version'" >&2; exit 1; }

work=$(mktemp -d "${TMPDIR:-/tmp}/boothscan-deb-XXXXXX")
trap 'rm -rf "$work"' EXIT
root="$work/root"
# /usr/lib, not /lib: Debian 12 is merged-/usr, its systemd and udev read both,
# and its lintian accepts both for a package that never shipped them in /lib.
unitdir=/usr/lib/systemd/system
udevdir=/usr/lib/udev/rules.d

install -d "$root/usr/bin" "$root$unitdir" "$root/usr/lib/sysusers.d" "$root/usr/lib/tmpfiles.d" \
  "$root$udevdir" "$root/etc/boothscan" "$root/usr/share/man/man1" "$root/usr/share/man/man8" \
  "$root/usr/share/doc/boothscan" "$root/DEBIAN"

# The ExecStart of the unit names /usr/bin/boothscand.
grep -q '^ExecStart=/usr/bin/boothscand ' systemd/boothscand.service ||
  { echo "make_deb: systemd/boothscand.service: ExecStart is not /usr/bin/boothscand" >&2; exit 1; }
for b in boothscan boothscand; do
  install -m 0755 "$build/bin/$b" "$root/usr/bin/$b"
  "${cross}strip" --strip-unneeded --remove-section=.comment --remove-section=.note "$root/usr/bin/$b"
done
install -m 0644 systemd/boothscand.service systemd/boothscan.socket "$root$unitdir/"
install -m 0644 systemd/sysusers.d/boothscan.conf "$root/usr/lib/sysusers.d/boothscan.conf"
install -m 0644 systemd/tmpfiles.d/boothscan.conf "$root/usr/lib/tmpfiles.d/boothscan.conf"
install -m 0644 systemd/udev/60-boothscan.rules "$root$udevdir/60-boothscan.rules"

# The source tree's config replays ../build/demo-recording, which means nothing
# installed: point it at the state directory, where `boothscan synth` can
# write the demo recording (the package does not ship 13 MB of it).
config="$root/etc/boothscan/boothscan.toml"
sed -e '11s|.*|# As installed, both cameras replay a synthetic booth recording that|' \
    -e '12s|.*|# `boothscan synth -o /var/lib/boothscan/demo-recording` writes (as user boothscan).|' \
    -e '86s|.*|# backend. As installed, the synthetic booth recording written by|' \
    -e '87s|.*|#   sudo -u boothscan boothscan synth -o /var/lib/boothscan/demo-recording|' \
    -e '88s|.*|# (relative paths are taken from /etc/boothscan). Required when a camera uses replay.|' \
    -e '89s|^recording = "../build/demo-recording"$|recording = "/var/lib/boothscan/demo-recording"|' \
    config/boothscan.toml > "$config"
chmod 0644 "$config"
grep -qx 'recording = "/var/lib/boothscan/demo-recording"' "$config" ||
  { echo "make_deb: config/boothscan.toml changed: the replay.recording line 89 was not rewritten" >&2; exit 1; }
echo /etc/boothscan/boothscan.toml > "$root/DEBIAN/conffiles"

gzip -9nc packaging/man/boothscan.1 > "$root/usr/share/man/man1/boothscan.1.gz"
gzip -9nc packaging/man/boothscand.8 > "$root/usr/share/man/man8/boothscand.8.gz"
install -m 0644 "$pkg/copyright" "$root/usr/share/doc/boothscan/copyright"
# A native package (no Debian revision): its changelog is changelog.gz.
gzip -9nc "$pkg/changelog" > "$root/usr/share/doc/boothscan/changelog.gz"
chmod 0644 "$root"/usr/share/man/man*/*.gz "$root/usr/share/doc/boothscan/changelog.gz"

for s in postinst prerm postrm; do install -m 0755 "$pkg/$s" "$root/DEBIAN/$s"; done

# Shared-library dependencies of the target architecture: dpkg-shlibdeps reads
# the installed :ARCH packages' shlibs/symbols and wants a debian/control.
mkdir -p "$work/src/debian"
printf 'Source: boothscan\n\nPackage: boothscan\nArchitecture: any\n' > "$work/src/debian/control"
depends=$(cd "$work/src" && DEB_HOST_ARCH="$arch" dpkg-shlibdeps -O -e"$root/usr/bin/boothscan" \
  -e"$root/usr/bin/boothscand" 2>"$work/shlibdeps.err" | sed -n 's/^shlibs:Depends=//p') ||
  { cat "$work/shlibdeps.err" >&2; exit 1; }
[ -n "$depends" ] || { echo "make_deb: dpkg-shlibdeps gave no dependencies" >&2; cat "$work/shlibdeps.err" >&2; exit 1; }
grep -v '^$' "$work/shlibdeps.err" >&2 || true

size=$(du -sk --exclude=DEBIAN "$root" | cut -f1)
sed -e "s|@VERSION@|$version|" -e "s|@ARCH@|$arch|" -e "s|@SIZE@|$size|" -e "s|@DEPENDS@|$depends|" \
  "$pkg/control.in" > "$root/DEBIAN/control"
(cd "$root" && find . -path ./DEBIAN -prune -o -type f -printf '%P\n' | LC_ALL=C sort |
  xargs md5sum) > "$root/DEBIAN/md5sums"
chmod 0644 "$root/DEBIAN/md5sums" "$root/DEBIAN/conffiles" "$root/DEBIAN/control"

mkdir -p "$(dirname "$out")"
dpkg-deb --root-owner-group -Zxz --build "$root" "$out" >/dev/null
echo "deb: $out ($(du -k "$out" | cut -f1) KiB; Depends: $depends, systemd)"

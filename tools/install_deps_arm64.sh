#!/usr/bin/env bash
# Prepares a Debian 12 amd64 host to cross-build boothscan for arm64 and to run
# the arm64 tests under user-mode emulation:
#   - adds the foreign architecture arm64 (dpkg --add-architecture) if absent,
#   - installs the host packages given before "--" (cross compiler, qemu),
#   - installs the packages after "--" as PKG:arm64 (the target's -dev packages
#     that install beside the host's, and OpenMesh's runtime library).
# Only what is missing is installed, and apt-get update runs only then, so a
# second run does nothing. Usage:
#   tools/install_deps_arm64.sh HOSTPKG... -- ARM64PKG...
# This changes the machine's package architectures: `make deps` never calls it.
set -euo pipefail
arch=arm64
host=() target=()
seen_sep=0
for a in "$@"; do
  if [ "$a" = -- ]; then seen_sep=1; continue; fi
  if [ "$seen_sep" -eq 1 ]; then target+=("$a:$arch"); else host+=("$a"); fi
done

installed() {
  [ "$(dpkg-query -W -f='${db:Status-Status}' "$1" 2>/dev/null || true)" = installed ]
}
missing=()
for pkg in "${host[@]}" "${target[@]}"; do
  installed "$pkg" || missing+=("$pkg")
done
have_arch=0
dpkg --print-foreign-architectures | grep -qx "$arch" && have_arch=1
if [ ${#missing[@]} -eq 0 ] && [ "$have_arch" -eq 1 ]; then
  echo "deps-arm64: architecture $arch and all $(( ${#host[@]} + ${#target[@]} )) packages present"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "deps-arm64: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo=sudo
fi
export DEBIAN_FRONTEND=noninteractive
if [ "$have_arch" -eq 0 ]; then
  echo "deps-arm64: adding the foreign architecture $arch"
  $sudo dpkg --add-architecture "$arch"
fi
echo "deps-arm64: installing ${missing[*]}"
# The arm64 package lists are new after --add-architecture; without them the
# :arm64 names are unknown. A failed update still leaves the lists we have.
$sudo apt-get update -q || echo "deps-arm64: apt-get update failed; trying the lists we have" >&2
# --no-remove: an :arm64 package that would replace a host one is refused, not obeyed.
$sudo apt-get install -y -q --no-install-recommends --no-remove "${missing[@]}"

#!/usr/bin/env bash
# Installs the Debian packages named on the command line that are not yet
# installed (so a second run does nothing), with sudo when not root.
set -euo pipefail
# With a foreign architecture added (make deps-arm64) a package may be
# installed for several; it counts when installed for this machine's
# architecture (or for all).
arch=$(dpkg --print-architecture)
missing=()
for pkg in "$@"; do
  status=$(dpkg-query -W -f='${db:Status-Status} ${Architecture}\n' "$pkg" 2>/dev/null || true)
  grep -qx "installed \($arch\|all\)" <<<"$status" || missing+=("$pkg")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#} Debian packages present"
  exit 0
fi
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo=sudo
fi
echo "deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# A fresh machine may have empty package lists; a stale list fails the install.
$sudo apt-get update -q || echo "deps: apt-get update failed; trying the lists we have" >&2
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"

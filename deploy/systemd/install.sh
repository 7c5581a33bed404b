#!/usr/bin/env bash
# Installs vortexd as a systemd service and starts it (deploy/README.md, "Deploy"):
#   /usr/local/bin/vortexd, /usr/local/bin/vortexd-health      (from the release build)
#   /etc/systemd/system/vortexd.service                          (deploy/systemd/vortexd.service)
#   /etc/vortexd/vortexd.conf                                    (kept when it exists already)
# then `systemctl daemon-reload` and `systemctl enable --now vortexd` (restart when running).
#
# Usage: deploy/systemd/install.sh [--build-dir DIR] [--root DIR] [--no-start]
#   --build-dir DIR  where bin/vortexd is (default build/release; built with deploy/build.sh when
#                    missing)
#   --root DIR       install below DIR instead of / (packaging, tests); no systemctl calls
#   --no-start       install only
# Idempotent. Needs root (or sudo) for / .
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
build="$repo/build/release"
root=""
start=1
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build="$(cd "$2" && pwd)"; shift 2 ;;
    --root) mkdir -p "$2"; root="$(cd "$2" && pwd)"; start=0; shift 2 ;;
    --no-start) start=0; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "install.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done

if [ ! -x "$build/bin/vortexd" ] || [ ! -x "$build/bin/vortexd-health" ]; then
  echo "install.sh: building (deploy/build.sh)"
  bash "$repo/deploy/build.sh"
fi

SUDO=""
if [ -z "$root" ] && [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

$SUDO install -d -m 0755 "$root/usr/local/bin" "$root/etc/systemd/system" "$root/etc/vortexd"
$SUDO install -m 0755 "$build/bin/vortexd" "$build/bin/vortexd-health" "$root/usr/local/bin/"
$SUDO install -m 0644 "$here/vortexd.service" "$root/etc/systemd/system/vortexd.service"
if [ -e "$root/etc/vortexd/vortexd.conf" ]; then
  echo "install.sh: keeping $root/etc/vortexd/vortexd.conf (the shipped one is $here/vortexd.conf)"
else
  $SUDO install -m 0644 "$here/vortexd.conf" "$root/etc/vortexd/vortexd.conf"
fi
echo "install.sh: installed into ${root:-/}"

if [ "$start" -eq 0 ]; then exit 0; fi
if [ ! -d /run/systemd/system ]; then
  echo "install.sh: systemd is not running here; start it later with: systemctl enable --now vortexd"
  exit 0
fi
$SUDO systemctl daemon-reload
$SUDO systemctl enable vortexd.service
$SUDO systemctl restart vortexd.service
$SUDO systemctl --no-pager --lines=5 status vortexd.service || true
echo "install.sh: health: $(/usr/local/bin/vortexd-health 127.0.0.1:50051 || true)"

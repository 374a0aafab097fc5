#!/usr/bin/env bash
# Installs everything quav-ftc needs on a fresh Debian machine: system packages, then the
# project itself (editable) with its test extras. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
[ "$(id -u)" = 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
# debootstrap: the clean roots the standalone-FMU tests run in; the rest: what the FMI tools in
# ../shared/tools/fmi need (OMSimulator, fmusim, the FMU Compliance Checker)
APT_PACKAGES="gcc make valgrind libtbb12 debootstrap libcurl4 libicu72 libxml2 libminizip1 libsundials-cvode6 zlib1g"
missing=""
for p in $APT_PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ]; then
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq $missing >/dev/null
fi
python3 -m pip install -q --disable-pip-version-check -e '.[test]'

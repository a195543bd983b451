#!/usr/bin/env bash
# System packages missionctl needs on Debian: libusb for open3d, graphviz for tree renders,
# chromium for the operator console's browser tests (tests/console, through Playwright).
set -euo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if ! dpkg -s libusb-1.0-0 graphviz chromium >/dev/null 2>&1; then
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q libusb-1.0-0 graphviz chromium
fi

#!/usr/bin/env bash
# System packages missionctl needs on Debian: libusb for open3d, graphviz for tree renders,
# chromium for the operator console's browser tests (tests/console, through Playwright), and
# iproute2 (ip) for the tests that give each agent its own network namespace.
set -euo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if ! dpkg -s libusb-1.0-0 graphviz chromium iproute2 >/dev/null 2>&1; then
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q libusb-1.0-0 graphviz chromium iproute2
fi

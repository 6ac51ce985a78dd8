#!/usr/bin/env bash
# Sets up the browser the replay page's test drives (tests/e2e/test_replay_page.py):
# Debian's headless-capable `chromium`, installed with apt-get when missing and this runs as
# root. Idempotent; used by the test suite.
set -euo pipefail
if command -v chromium >/dev/null || command -v chromium-browser >/dev/null; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "setup-browser: chromium missing; run as root or: apt-get install chromium" >&2
  exit 1
fi
apt-get update -qq
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null

#!/usr/bin/env bash
# Make sure the browser the browser tests drive is on this machine: Debian's chromium
# (/usr/bin/chromium). Playwright for Python drives it through executable_path, so
# Playwright's own browser download (which needs the internet) is never used.
# Called by `make test`; a no-op when chromium is already installed.
set -euo pipefail
CHROMIUM="${ECOROUTE_CHROMIUM:-/usr/bin/chromium}"
if [ -x "$CHROMIUM" ]; then
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "ensure-chromium: $CHROMIUM is missing and there is no apt-get; install Chromium" \
       "and set ECOROUTE_CHROMIUM to its path (the browser tests skip without it)" >&2
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    SUDO="sudo -n"
  else
    echo "ensure-chromium: $CHROMIUM is missing and apt-get needs root;" \
         "run: sudo apt-get install chromium (the browser tests skip without it)" >&2
    exit 0
  fi
fi
echo "ensure-chromium: $CHROMIUM is missing; installing the Debian packages chromium and" \
     "fonts-dejavu-core with apt-get as root (one-off, ~1-2 min): the map page's browser" \
     "tests drive it (set ECOROUTE_CHROMIUM to use another Chromium instead)" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
"$CHROMIUM" --version >&2

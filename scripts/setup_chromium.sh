#!/usr/bin/env bash
# Headless Chromium (the Debian package) for the tests that render an HTML report: installed only when `chromium`
# is not on PATH, so a second run does nothing. Quiet: apt's output goes to log/apt-chromium.txt and only its tail is
# shown when the install fails. Exit code 1 with the reason when Chromium cannot be installed.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
log() { echo "[setup_chromium] $*" >&2; }

command -v chromium >/dev/null 2>&1 && exit 0

command -v apt-get >/dev/null 2>&1 || { log "chromium is not installed and there is no apt-get to install it"; exit 1; }
SUDO=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 || { log "chromium is not installed; installing it needs root (no sudo here)"; exit 1; }
  SUDO=(sudo -n)
fi
mkdir -p "$ROOT/log"
out="$ROOT/log/apt-chromium.txt"
export DEBIAN_FRONTEND=noninteractive
# fonts-dejavu-core: without recommends a bare image may have no font at all, and the report's text would not render
install() { "${SUDO[@]}" apt-get install -y -q --no-install-recommends chromium fonts-dejavu-core >>"$out" 2>&1; }
: >"$out"
log "installing chromium with apt-get (log: log/apt-chromium.txt)"
# a fresh image often has no package lists yet: update only when the first try fails
if ! install; then
  { "${SUDO[@]}" apt-get update -q >>"$out" 2>&1 && install; } || {
    tail -n 20 "$out" >&2
    log "apt-get could not install chromium (full log: log/apt-chromium.txt)"
    exit 1
  }
fi
command -v chromium >/dev/null 2>&1 || { log "apt-get succeeded but chromium is still not on PATH"; exit 1; }

#!/usr/bin/env bash
# Installs what is missing: Debian packages (scripts/apt-packages.txt) and the Python venv (.venv,
# requirements.txt). Idempotent: a second run checks and returns in about a second.
# Usage: scripts/setup.sh            (needs root or sudo only when something is missing)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

log() { printf '\033[1;34m[setup]\033[0m %s\n' "$*"; }

mapfile -t PKGS < <(grep -v '^\s*#' "$ROOT/scripts/apt-packages.txt" | sed '/^\s*$/d')
missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  log "installing ${#missing[@]} Debian packages: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  log "Debian packages: all ${#PKGS[@]} present"
fi

VENV="$ROOT/.venv"
REQ_HASH="$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$VENV/.requirements.sha256" 2>/dev/null)" != "$REQ_HASH" ]; then
  log "creating the Python venv in $VENV"
  # Debian's interpreter, not pyenv's: ROS's Python modules live in /usr/lib/python3/dist-packages.
  /usr/bin/python3 -m venv --system-site-packages "$VENV"
  "$VENV/bin/pip" install -q --disable-pip-version-check -r "$ROOT/requirements.txt"
  echo "$REQ_HASH" > "$VENV/.requirements.sha256"
else
  log "Python venv: up to date"
fi

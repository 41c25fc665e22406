#!/usr/bin/env bash
# Soak run of the whole system: HOURS (1) of simulated robot time (a bench run of scenario S1-2, the BIM world
# with walking people, its route looping through the rooms) played fast through launch/localization.launch,
# with the nodelet manager's memory and CPU sampled from /proc and the pose error taken against the ground truth.
# Prints the memory curve, the memory slope after warm-up, and error / CPU per scan per 10-minute window.
# Needs the workspace built (scripts/build.sh). About 25 min for 1 hour (the bench run, then the playback).
# Usage: scripts/soak.sh [HOURS] [--rate R (4)] [--out DIR (out/soak)] [--check] [other options of
#        src/gmcl_handoff/test/system_soak.py: --help]
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
HOURS=1
if [ $# -gt 0 ] && [[ "$1" =~ ^[0-9.]+$ ]]; then HOURS="$1"; shift; fi
[ -f "$ROOT/install/setup.bash" ] || { echo "soak: build the workspace first (scripts/build.sh)" >&2; exit 2; }
# shellcheck disable=SC1091
source "$ROOT/install/setup.bash"
MINUTES="$(/usr/bin/python3 -c "print(float('$HOURS') * 60)")"
exec /usr/bin/python3 "$ROOT/src/gmcl_handoff/test/system_soak.py" --workspace "$ROOT" --minutes "$MINUTES" "$@"

#!/usr/bin/env bash
# The scenario bench's tests (pytest, about 2 minutes): scenario generator, simulator (through simulate_run),
# metrics, and one end-to-end bench run with a private ROS master and the fake localizer.
# Needs the workspace built (scripts/build.sh); sources install/setup.bash (BENCH_SETUP overrides it).
# Extra arguments go to pytest (e.g. --junitxml=FILE, -k NAME).
set -eo pipefail
BENCH="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ROOT="$(dirname "$BENCH")"
SETUP="${BENCH_SETUP:-$ROOT/install/setup.bash}"
if [ ! -f "$SETUP" ]; then
  echo "bench tests: $SETUP not found: build the workspace first (scripts/build.sh)" >&2
  exit 2
fi
# shellcheck disable=SC1090
source "$SETUP"
export ROS_HOME="${ROS_HOME:-$ROOT/log/ros_home}"
mkdir -p "$ROS_HOME"
exec "$ROOT/.venv/bin/python" -m pytest "$BENCH/tests" -q -p no:cacheprovider "$@"

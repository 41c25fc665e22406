#!/usr/bin/env bash
# Installs what is missing (scripts/setup.sh) and builds the workspace with colcon into build/ install/.
# Extra arguments go to colcon build (e.g. --packages-select bim_map_server).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
cd "$ROOT"
# One build at a time in this workspace (colcon shares install/ between packages).
mkdir -p log
exec 9>log/.build.lock
flock 9
export MAKEFLAGS="${MAKEFLAGS:--j$(nproc)}"
printf '\033[1;34m[build]\033[0m colcon build\n'
# --base-paths src: the top-level CMakeLists.txt is the catkin workspace file, not a package.
colcon build --base-paths src --parallel-workers 1 \
  --event-handlers console_stderr+ \
  --cmake-args -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 \
    -DBIM_TOOLS_PYTHON="$ROOT/.venv/bin/python" \
  "$@" || { echo "[build] FAILED: see log/latest_build/*/stdout_stderr.log" >&2; exit 1; }

#!/usr/bin/env bash
# Sanitizers: builds the C++ unit tests (the catkin gtests of all four packages, ROS-free cores; not the
# rostests) with AddressSanitizer + UndefinedBehaviorSanitizer (clang++, -O1) and runs them with ctest; exits
# non-zero on any failing test or sanitizer report (ASan errors and leaks abort the test, UBSan is
# -fno-sanitize-recover).
#
#   scripts/sanitize.sh [PKG...]          (default: every package with gtests)
#
# The build is the workspace as one CMake project (the top-level CMakeLists.txt, catkin's workspace mode)
# in build_asan/, apart from build/ install/: there only the gtests and the libraries they link are built,
# not the nodelets and tools (a colcon build of everything under ASan took twice as long). clang++: it compiles
# these template-heavy sources (Eigen, Ceres) under the sanitizers about 30 % faster than g++, and it is the
# fuzzers' compiler.
# Third-party libraries (MRPT, Ceres, PCL, OpenCV, protobuf, yaml-cpp) come from Debian, uninstrumented.
# Suppressions, only for reports proven to be inside them: scripts/sanitizers/*.supp (each entry says why).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
packages=("$@")

# A shell that sourced install/setup.bash (as scripts/test.sh does) would let CMake and the loader find the
# uninstrumented workspace: drop install/ and build/ from the search paths.
strip_workspace() {
  local value="${!1:-}" out="" part
  IFS=: read -r -a parts <<<"$value"
  for part in "${parts[@]}"; do
    [[ -z "$part" || "$part" == "$ROOT/install"* || "$part" == "$ROOT/build/"* ]] && continue
    out="${out:+$out:}$part"
  done
  if [[ -n "$out" ]]; then export "$1=$out"; else unset "$1"; fi
}
for v in CMAKE_PREFIX_PATH LD_LIBRARY_PATH PKG_CONFIG_PATH PYTHONPATH ROS_PACKAGE_PATH COLCON_PREFIX_PATH \
         AMENT_PREFIX_PATH PATH; do
  strip_workspace "$v"
done

SAN_FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
OUT="$ROOT/build_asan"
start=$(date +%s)
# A folder configured with another compiler (CMake cannot switch it) is started afresh.
if [[ -f "$OUT/CMakeCache.txt" ]] && ! grep -q '^CMAKE_CXX_COMPILER:.*clang++' "$OUT/CMakeCache.txt"; then rm -rf "$OUT"; fi
mkdir -p "$OUT"
touch "$OUT/CATKIN_IGNORE" "$OUT/COLCON_IGNORE"
printf '\033[1;34m[sanitize]\033[0m configuring the workspace (ASan + UBSan) in build_asan/\n'
cmake -S "$ROOT" -B "$OUT" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  -DCMAKE_CXX_FLAGS="$SAN_FLAGS" -DCMAKE_C_FLAGS="$SAN_FLAGS" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 \
  -DBIM_TOOLS_PYTHON="$ROOT/.venv/bin/python" >"$OUT/configure.log" 2>&1 \
  || { tail -40 "$OUT/configure.log" >&2; echo "[sanitize] FAILED: configure, see build_asan/configure.log" >&2; exit 1; }

# catkin registers each gtest with ctest as _ctest_<pkg>_gtest_<target>.
pattern="_gtest_"
if [[ ${#packages[@]} -gt 0 ]]; then pattern="_ctest_($(IFS='|'; echo "${packages[*]}"))_gtest_"; fi
mapfile -t gtests < <(cd "$OUT" && ctest -N -R "$pattern" | sed -n 's/^ *Test *#[0-9]*: _ctest_.*_gtest_//p')
[[ ${#gtests[@]} -gt 0 ]] || { echo "[sanitize] no gtests found for: ${packages[*]:-all}" >&2; exit 2; }
printf '\033[1;34m[sanitize]\033[0m building %s\n' "${gtests[*]}"
cmake --build "$OUT" -j"$(nproc)" --target "${gtests[@]}" >"$OUT/build.log" 2>&1 \
  || { grep -E -A5 "error|Error" "$OUT/build.log" | head -60 >&2; echo "[sanitize] FAILED: build, see build_asan/build.log" >&2; exit 1; }
printf '[sanitize] built in %s s\n' "$(( $(date +%s) - start ))"

SUPP="$ROOT/scripts/sanitizers"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=0:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1:suppressions=$SUPP/asan.supp"
export LSAN_OPTIONS="suppressions=$SUPP/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$SUPP/ubsan.supp"
# Four long scenario runs of the graph localizer (thousands of scans through the same matching, window and
# covariance code the shorter tests exercise) take 400 s under ASan, more than every other gtest together; they
# run un-instrumented in `colcon test`. SANITIZE_ALL=1 runs them here too.
SLOW="GraphLocalizer.ScanToScanEdgesHoldTheHeadingWhereClutterHidesTheWalls:GraphLocalizer.AlongACorridorWithPeriodicDoorsItFollowsOdometryAndKnowsIt"
SLOW+=":GraphLocalizer.TracksASimulatedRunWithinTwoCentimetres:GraphLocalizer.IsDeterministicForTheSameInput"
if [[ "${SANITIZE_ALL:-0}" != 1 ]]; then export GTEST_FILTER="-$SLOW"; fi
status=0
(cd "$OUT" && ctest -R "$pattern" -j"$(nproc)" --output-on-failure) || status=1
printf '[sanitize] %s s\n' "$(( $(date +%s) - start ))"
if [[ $status -ne 0 ]]; then
  printf '\033[1;31m[sanitize] FAILED\033[0m (reports above; results in build_asan/test_results/)\n'
else
  printf '\033[1;32m[sanitize] all gtests clean under ASan + UBSan\033[0m\n'
fi
exit "$status"

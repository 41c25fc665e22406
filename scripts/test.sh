#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs every test (C++ gtest, rostest, pytest, fuzzing,
# the gtests under sanitizers)
# and exits non-zero on any failure. JUnit results end up in build/<pkg>/test_results/.
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/build.sh" "$@"
cd "$ROOT"
# shellcheck disable=SC1091
source install/setup.bash
# Keep ROS logs of test runs out of ~/.ros; rostest starts its own master on a free port per test.
export ROS_HOME="${ROS_HOME:-$ROOT/log/ros_home}"
mkdir -p "$ROS_HOME"
printf '\033[1;34m[test]\033[0m colcon test\n'
status=0
colcon test --base-paths src --return-code-on-test-failure \
  --event-handlers console_cohesion+ "$@" || status=$?
colcon test-result --test-result-base build --verbose || status=$?
# Fuzzing (libFuzzer, 60 s per target from the committed seeds) and the gtests under ASan + UBSan, each in
# its own build folder (build_fuzz/, build_asan/).
printf '\033[1;34m[test]\033[0m fuzzing\n'
"$ROOT/scripts/fuzz.sh" 60 || status=$?
printf '\033[1;34m[test]\033[0m sanitizers\n'
"$ROOT/scripts/sanitize.sh" || status=$?
# The scenario bench (bench/, not a colcon package): generator, simulator, metrics, one end-to-end run.
printf '\033[1;34m[test]\033[0m bench tests\n'
mkdir -p build/bench
"$ROOT/bench/tests/run_tests.sh" --junitxml="$ROOT/build/bench/pytest-bench.xml" || status=$?
if [ "$status" -ne 0 ]; then
  printf '\033[1;31m[test] FAILED\033[0m\n'
else
  printf '\033[1;32m[test] all tests passed\033[0m\n'
fi
exit "$status"

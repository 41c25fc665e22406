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
status=0
# gmcl_handoff's tests (the system rostests: two thirds of the test time) run alongside the other packages'
# tests, one process each: colcon would start them only after graph_localizer's, on which gmcl_handoff depends.
# Every test paces itself by sim time or replays in-process; the scenario bench's tests (bench/, not a colcon
# package: five minutes of both cores) wait for the system rostests all the same: those play their bags at real
# time, and with both cores taken by the bench one in a few runs handed over later or 30 cm off (S2-2's RMSE
# after the hand-off 6.2 cm once, 1.2-1.5 cm otherwise). Each invocation logs to its own folder.
printf '\033[1;34m[test]\033[0m colcon test (gmcl_handoff in the background: build/gmcl_handoff.test.log)\n'
colcon --log-base log/test_gmcl_handoff test --base-paths src --packages-select gmcl_handoff \
  --return-code-on-test-failure --event-handlers console_cohesion+ "$@" >build/gmcl_handoff.test.log 2>&1 &
gmcl_pid=$!
colcon --log-base log/test_others test --base-paths src --packages-skip gmcl_handoff --return-code-on-test-failure \
  --event-handlers console_cohesion+ "$@" || status=$?
printf '\033[1;34m[test]\033[0m waiting for the gmcl_handoff tests\n'
wait "$gmcl_pid" || status=$?
cat build/gmcl_handoff.test.log
printf '\033[1;34m[test]\033[0m bench tests\n'
mkdir -p build/bench
"$ROOT/bench/tests/run_tests.sh" --junitxml="$ROOT/build/bench/pytest-bench.xml" || status=$?
colcon test-result --test-result-base build --verbose || status=$?
# Fuzzing (libFuzzer, 60 s per target from the committed seeds) and the gtests under ASan + UBSan, each in
# its own build folder (build_fuzz/, build_asan/).
printf '\033[1;34m[test]\033[0m fuzzing\n'
"$ROOT/scripts/fuzz.sh" 60 || status=$?
printf '\033[1;34m[test]\033[0m sanitizers\n'
"$ROOT/scripts/sanitize.sh" || status=$?
if [ "$status" -ne 0 ]; then
  printf '\033[1;31m[test] FAILED\033[0m\n'
else
  printf '\033[1;32m[test] all tests passed\033[0m\n'
fi
exit "$status"

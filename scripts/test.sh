#!/usr/bin/env bash
# The README's test command: set-up (idempotent), then every test.
#   1. pytest unit tests (no master), junit XML into build/test_results/pytest/,
#   2. every rostest suite (catkin's per-test run_tests targets), in two lanes on 2 cores: lane A
#      runs the heavy simulations one after another (DIFFBOT_HEAVY_TESTS), then helps lane B with
#      the rest; two heavy simulations never run at once. DIFFBOT_TEST_LANES=1: one at a time.
#   3. catkin_test_results over build/test_results: non-zero on any failure, error or missing result,
#      and scripts/check_test_results.py: non-zero when a rostest ran zero test cases.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
# shellcheck disable=SC1091
source scripts/env.sh
start=$(date +%s)

rm -rf build/test_results
mkdir -p build/test_results/pytest
echo "[test] pytest (unit tests, no master)"
pytest_rc=0
/usr/bin/python3 -m pytest -q --junitxml=build/test_results/pytest/pytest-unit.xml || pytest_rc=$?

echo "[test] rostest suites (two lanes)"
catkin_make --source . -DPYTHON_EXECUTABLE=/usr/bin/python3 tests >build/run_tests.log 2>&1 || {
  tail -40 build/run_tests.log; echo "[test] building the tests failed"; exit 1; }
# every rostest's own make target, e.g. run_tests_diffbot_tests_rostest_e2e_mapping.test
mapfile -t all_tests < <(make -C build help | sed -n 's/^\.\.\. \(run_tests_[a-z_]*_rostest_.*\.test\)$/\1/p')
heavy_re="${DIFFBOT_HEAVY_TESTS:-_rostest_(e2e_|kidnap|slam_room_corridor)}"
heavy=(); light=()
for t in "${all_tests[@]}"; do
  if [[ "$t" =~ $heavy_re ]]; then heavy+=("$t"); else light+=("$t"); fi
done
echo "[test] ${#all_tests[@]} rostests: ${#heavy[@]} heavy in lane A, the rest shared"
rm -rf build/test_claims && mkdir -p build/test_claims
run_one() {   # run_one LOG TARGET
  local t0; t0=$(date +%s)
  make -C build "$2" >>"$1" 2>&1 || echo "[test] make $2 failed" >>"$1"
  echo "[test] $2: $(( $(date +%s) - t0 )) s" >>"$1"
}
lane() {      # lane LOG HEAVY...: the heavy tests given, then unclaimed light ones
  local log="$1"; shift
  for t in "$@"; do run_one "$log" "$t"; done
  for t in "${light[@]}"; do
    if mkdir "build/test_claims/$t" 2>/dev/null; then run_one "$log" "$t"; fi
  done
}
: >build/run_tests_a.log; : >build/run_tests_b.log
if [ "${DIFFBOT_TEST_LANES:-2}" = "1" ]; then
  lane build/run_tests_a.log "${heavy[@]}"
else
  lane build/run_tests_a.log "${heavy[@]}" &
  lane_a=$!
  lane build/run_tests_b.log
  wait "$lane_a"
fi
cat build/run_tests_a.log build/run_tests_b.log >>build/run_tests.log
grep -hE '^\s*(\[ROSTEST\]|\[Testcase|\* RESULT|.*FAILURE|.*ERROR|\[test\] )' build/run_tests_a.log build/run_tests_b.log || true

echo "[test] catkin_test_results"
results_rc=0
catkin_test_results --verbose build/test_results || results_rc=$?
empty_rc=0
/usr/bin/python3 scripts/check_test_results.py build/test_results || empty_rc=$?
echo "[test] took $(( $(date +%s) - start )) s"
if [ "$pytest_rc" -ne 0 ] || [ "$results_rc" -ne 0 ] || [ "$empty_rc" -ne 0 ]; then
  echo "[test] FAILED (pytest rc=$pytest_rc, catkin_test_results rc=$results_rc, empty rostests rc=$empty_rc)"
  exit 1
fi
echo "[test] all tests passed"

#!/usr/bin/env bash
# The README's test command: set-up (idempotent), then every test.
#   1. pytest unit tests (no master), junit XML into build/test_results/pytest/,
#   2. every rostest suite through `catkin_make run_tests`,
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

echo "[test] rostest suites (catkin_make run_tests)"
catkin_make --source . -DPYTHON_EXECUTABLE=/usr/bin/python3 run_tests -j1 >build/run_tests.log 2>&1 || {
  tail -40 build/run_tests.log; echo "[test] catkin_make run_tests failed"; exit 1; }
grep -E '^\s*(\[ROSTEST\]|\[Testcase|\* RESULT|.*FAILURE|.*ERROR)' build/run_tests.log || true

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

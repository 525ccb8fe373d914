#!/usr/bin/env bash
# Runs every test: set-up (packages, workspace, build), the ARM cross-build of the
# firmware, all catkin tests, catkin_lint, the fuzzers, the install-space test and the
# planner demo five times per planner (no wheel slip); the
# verdict is catkin_test_results' (catkin_make run_tests itself exits 0 when tests fail).
# Usage: bash scripts/test.sh   (env KIWI_WS: the workspace; KIWI_FUZZ_RUNS: inputs per SDO fuzz target; KIWI_FUZZ_SECONDS: seconds per other fuzz target;
#                                KIWI_DEMO_RUNS: planner demo runs per planner, default 5, 0 = none)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/help.sh"
kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
kiwi_setup

if [ -f "$KIWI_SRC_DIR/firmware/build_arm.sh" ]; then
  echo "== firmware: Cortex-M4 cross-build =="
  sh "$KIWI_SRC_DIR/firmware/build_arm.sh"
fi

echo "== catkin tests =="
results="$KIWI_WS/build/test_results"
rm -rf "$results"
(cd "$KIWI_WS" && catkin_make run_tests -DPYTHON_EXECUTABLE=/usr/bin/python3 -j"$(nproc)" >"$KIWI_WS/run_tests.log" 2>&1) || {
  tail -50 "$KIWI_WS/run_tests.log"; echo "test: building or running the tests failed (log: $KIWI_WS/run_tests.log)"; exit 1; }
grep -E '^\[( +OK|  FAILED|  PASSED|==========)\]|tests? ran|FAILURE|Error' "$KIWI_WS/run_tests.log" | grep -vE '^\[ +OK' | tail -40 || true
# The script checks below write JUnit XML next to the catkin tests': it carries their verdict.
echo "== catkin_lint =="
bash "$KIWI_SRC_DIR/scripts/lint.sh" "$results/kiwi_controller" || true
echo "== fuzzing (libFuzzer: the SDO targets ${KIWI_FUZZ_RUNS:-1000000} inputs, the others ${KIWI_FUZZ_SECONDS:-20} s) =="
bash "$KIWI_SRC_DIR/scripts/fuzz.sh" "$results/kiwi_controller" || true
echo "== install space (a clean workspace's catkin_make install, run from install/setup.bash) =="
bash "$KIWI_SRC_DIR/scripts/install_test.sh" "$results/kiwi_controller" || true

if [ "${KIWI_DEMO_RUNS:-5}" != 0 ]; then
  echo "== planner demo, ${KIWI_DEMO_RUNS:-5} runs per planner, no wheel slip (scripts/demo_runs.sh) =="
  bash "$KIWI_SRC_DIR/scripts/demo_runs.sh" --runs "${KIWI_DEMO_RUNS:-5}" --markdown "$KIWI_WS/demo_runs.md" \
    "$results/kiwi_controller" || true
fi

echo "== verdict =="
verdict=0
catkin_test_results "$results" >"$KIWI_WS/verdict.log" 2>&1 || verdict=$?
if [ "$verdict" -ne 0 ]; then
  catkin_test_results --verbose "$results" 2>&1 | grep -E -A4 '<failure|<error' | head -80 || true
fi
grep -vE '^$' "$KIWI_WS/verdict.log" | tail -25
# A plain closing line: "N passed, N failed".
summary=$(grep -E '^Summary:' "$KIWI_WS/verdict.log" || true)
if [[ "$summary" =~ ([0-9]+)\ tests,\ ([0-9]+)\ errors,\ ([0-9]+)\ failures,\ ([0-9]+)\ skipped ]]; then
  total=${BASH_REMATCH[1]} errors=${BASH_REMATCH[2]} failures=${BASH_REMATCH[3]} skipped=${BASH_REMATCH[4]}
  echo "$((total - errors - failures - skipped)) passed, $((errors + failures)) failed, $skipped skipped"
else
  echo "test: no test results found in $results"; exit 1
fi
exit "$verdict"

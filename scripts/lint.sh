#!/usr/bin/env bash
# catkin_lint on the package as the workspace sees it ($KIWI_WS/src/kiwi_controller): no
# error and no warning allowed (-W1 --strict; notices are not counted). Writes
# lint-catkin_lint.xml into $1 (default: the catkin test results) so catkin_test_results
# counts it.
# Usage: bash scripts/lint.sh [RESULTS_DIR]   (env KIWI_WS: the workspace)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/help.sh"
kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"
source "$here/setup.sh"   # KIWI_WS
source "$here/junit.sh"
results="${1:-$KIWI_WS/build/test_results/kiwi_controller}"
log="$KIWI_WS/catkin_lint.log"
mkdir -p "$results"

start=$(date +%s)
status=0
catkin_lint -W1 --strict --pkg kiwi_controller --package-path "$KIWI_WS/src" >"$log" 2>&1 || status=$?
problems=$(grep -cE '^kiwi_controller: .*(error|warning):' "$log" || true)
junit_begin lint
if [ "$status" -eq 0 ] && [ "$problems" -eq 0 ]; then
  echo "lint: catkin_lint -W1: 0 errors, 0 warnings"
  junit_case catkin_lint $(( $(date +%s) - start ))
else
  echo "lint: catkin_lint -W1 FAILED (exit $status, $problems problems; log $log):"
  grep -vE '^catkin_lint: (cannot load rosdep|unknown dependencies)' "$log" | head -30
  junit_case catkin_lint $(( $(date +%s) - start )) \
    "catkin_lint -W1: $problems errors or warnings (exit $status), see $log"
fi
junit_end "$results/lint-catkin_lint.xml"
[ "$junit_failures" -eq 0 ]

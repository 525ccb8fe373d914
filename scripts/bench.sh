#!/usr/bin/env bash
# Benchmarks (not part of the test verdict): the limiter step (Google Benchmark) and the
# whole-process time of `kiwi_design report`. Numbers go into the README by hand.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
kiwi_setup
bin="$KIWI_WS/devel/lib/kiwi_controller"
echo "== core: ns per call (median of 5 repetitions) =="
"$bin/kiwi_core_bench" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true 2>/dev/null |
  grep -E '^BM_.*_median'
echo "== kiwi_design report: wall time per whole process (100 runs) =="
runs=100
start=$(date +%s%N)
for _ in $(seq "$runs"); do "$bin/kiwi_design" report --config "$KIWI_SRC_DIR/config/ethon.yaml" >/dev/null; done
end=$(date +%s%N)
echo "mean $(( (end - start) / runs / 1000 )) us per run over $runs runs"

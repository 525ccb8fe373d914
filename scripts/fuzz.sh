#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, with AddressSanitizer and UBSan: test/fuzz/CMakeLists.txt,
# built in $KIWI_WS/fuzz) and runs each for a bounded time: the CAN frame decoders of the
# protocol header, the userspace bus's datagram decoder, the amplifier firmware's frame
# handling and its SDO server, the master's SDO client. The two SDO targets run KIWI_FUZZ_RUNS
# inputs each (default 10^6); one that has not reached them within KIWI_FUZZ_MAX_SECONDS
# (default 300) fails, like a crash. The others run KIWI_FUZZ_SECONDS each (default 20).
# Writes one JUnit XML per target into $1 (default: the catkin test results) so
# catkin_test_results counts them; a build that fails is a failing fuzz-build test.
# Usage: scripts/fuzz.sh [RESULTS_DIR]   env: KIWI_FUZZ_RUNS, KIWI_FUZZ_MAX_SECONDS, KIWI_FUZZ_SECONDS
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/help.sh"
kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$src/scripts/junit.sh"
ws="${KIWI_WS:?run through scripts/test.sh, or set KIWI_WS to the catkin workspace}"
results="${1:-$ws/build/test_results/kiwi_controller}"
counted_runs="${KIWI_FUZZ_RUNS:-1000000}"
counted_seconds="${KIWI_FUZZ_MAX_SECONDS:-300}"
timed_seconds="${KIWI_FUZZ_SECONDS:-20}"
counted_targets=" fuzz_sdo_server fuzz_sdo_client "  # the issue's 10^6 inputs
out="$ws/fuzz"
mkdir -p "$out" "$results"
rm -f "$results/fuzz-build.xml"

start=$(date +%s)
if ! { cmake -S "$src/test/fuzz" -B "$out" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ &&
       cmake --build "$out" -j"$(nproc)"; } >"$out/build.log" 2>&1; then
  tail -30 "$out/build.log"
  echo "fuzz: building the fuzz targets failed (log: $out/build.log)"
  junit_begin fuzz
  junit_case build $(( $(date +%s) - start )) "building test/fuzz failed, see $out/build.log"
  junit_end "$results/fuzz-build.xml"
  exit 1
fi
mapfile -t targets <"$out/fuzz_targets.txt"  # written by test/fuzz/CMakeLists.txt

failed=0
for target in "${targets[@]}"; do
  corpus="$out/corpus_$target"
  mkdir -p "$corpus"
  log="$out/$target.log"
  if [[ "$counted_targets" == *" $target "* ]]; then wanted_runs=$counted_runs seconds=$counted_seconds
  else wanted_runs=0 seconds=$timed_seconds; fi
  start=$(date +%s)
  # A crashing input goes next to the log (-artifact_prefix), not into the current directory.
  if "$out/$target" -runs="$([ "$wanted_runs" -gt 0 ] && echo "$wanted_runs" || echo -1)" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
       -artifact_prefix="$out/$target-" "$corpus" >"$log" 2>&1; then
    status=0
  else
    status=$?
  fi
  elapsed=$(( $(date +%s) - start ))
  runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo 0)
  junit_begin fuzz
  if [ "$status" -eq 0 ] && [ "$runs" -lt "$wanted_runs" ]; then
    failed=1
    echo "fuzz: $target FAILED: $runs inputs in ${elapsed} s, fewer than the $wanted_runs wanted within $seconds s"
    junit_case "$target" "$elapsed" "$runs inputs, fewer than $wanted_runs within $seconds s"
  elif [ "$status" -eq 0 ]; then
    echo "fuzz: $target: $runs inputs in ${elapsed} s, no crash, no sanitizer report"
    junit_case "$target" "$elapsed"
  else
    failed=1
    echo "fuzz: $target FAILED (exit $status); log $log:"
    tail -30 "$log"
    junit_case "$target" "$elapsed" "libFuzzer exit $status, see $log"
  fi
  junit_end "$results/fuzz-$target.xml"
done
exit "$failed"

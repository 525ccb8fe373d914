#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, with AddressSanitizer and UBSan) and runs each for a
# bounded time: the CAN frame decoders of the protocol header, the userspace bus's datagram
# decoder, and the amplifier firmware's frame handling. Writes one JUnit XML per target into
# $1 (default: the catkin test results) so catkin_test_results counts them.
# Usage: scripts/fuzz.sh [RESULTS_DIR]   env: KIWI_FUZZ_SECONDS (default 20 per target)
set -euo pipefail
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ws="${KIWI_WS:?run through scripts/test.sh, or set KIWI_WS to the catkin workspace}"
results="${1:-$ws/build/test_results/kiwi_controller}"
seconds="${KIWI_FUZZ_SECONDS:-20}"
out="$ws/fuzz"
mkdir -p "$out" "$results"
flags=(-g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -I"$src/include" -I"$src/firmware/include" -I/usr/include/eigen3)

clang -g -O1 -fsanitize=fuzzer-no-link,address,undefined -std=c99 -I"$src/firmware/include" \
  -c "$src/firmware/src/kiwi_servo.c" -o "$out/kiwi_servo.o"
clang++ -std=c++17 "${flags[@]}" "$src/test/fuzz/fuzz_canopen_decode.cpp" -o "$out/fuzz_canopen_decode"
clang++ -std=c++17 "${flags[@]}" "$src/test/fuzz/fuzz_udp_datagram.cpp" \
  "$src/src/can/udp_bus_transport.cpp" "$src/src/can/transport.cpp" "$src/src/can/socketcan_transport.cpp" \
  -lpthread -o "$out/fuzz_udp_datagram"
clang++ -std=c++17 "${flags[@]}" "$src/test/fuzz/fuzz_servo_frames.cpp" "$out/kiwi_servo.o" -o "$out/fuzz_servo_frames"

failed=0
for target in fuzz_canopen_decode fuzz_udp_datagram fuzz_servo_frames; do
  corpus="$out/corpus_$target"
  mkdir -p "$corpus"
  log="$out/$target.log"
  start=$(date +%s)
  # A crashing input goes next to the log (-artifact_prefix), not into the current directory.
  if "$out/$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
       -artifact_prefix="$out/$target-" "$corpus" >"$log" 2>&1; then
    status=0
  else
    status=$?
  fi
  elapsed=$(( $(date +%s) - start ))
  runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo 0)
  if [ "$status" -eq 0 ]; then
    echo "fuzz: $target: $runs inputs in ${elapsed} s, no crash, no sanitizer report"
    failure=""
  else
    failed=1
    echo "fuzz: $target FAILED (exit $status); log $log:"
    tail -30 "$log"
    failure="<failure message=\"libFuzzer exit $status, see $log\"/>"
  fi
  cat >"$results/fuzz-$target.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<testsuite name="fuzz" tests="1" failures="$([ -n "$failure" ] && echo 1 || echo 0)" errors="0" time="$elapsed">
  <testcase classname="fuzz" name="$target" time="$elapsed">$failure</testcase>
</testsuite>
XML
done
exit "$failed"

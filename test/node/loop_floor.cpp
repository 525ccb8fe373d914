// The platform's floor for the control loop's start jitter (docs/node.md "Timing").
//   kiwi_loop_floor [RATE_HZ] [SECONDS] [RT_PRIORITY] [BUSY_WAIT_US]   (defaults 1000 60 80 100)
// The node's own waiting method (PeriodicSchedule, SCHED_FIFO, mlockall, pre-faulted stack)
// with no work at all in the cycle: what it reports is what the machine allows any loop,
// so a node figure close to it is the platform's, not the node's. Deadlines skipped in a
// stall count as late, as in the node. Prints one JSON line; exit 2 on a bad argument.
#include <sched.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "kiwi_controller/master/loop_timing.hpp"
#include "kiwi_controller/ros/controller_realtime.hpp"

namespace {

bool parse(const char* text, double low, double high, double& out) {
  char* end = nullptr;
  out = std::strtod(text, &end);
  return end != text && *end == '\0' && out >= low && out <= high;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace kiwi_controller;
  double rate_hz = 1000, seconds = 60, priority = 80, busy_wait_us = 100;
  const char* names[] = {"RATE_HZ", "SECONDS", "RT_PRIORITY", "BUSY_WAIT_US"};
  double* values[] = {&rate_hz, &seconds, &priority, &busy_wait_us};
  const double lows[] = {1, 0.1, 0, 0}, highs[] = {10000, 3600, 99, 1000};
  for (int i = 1; i < argc; ++i) {
    if (i > 4 || !parse(argv[i], lows[i - 1], highs[i - 1], *values[i - 1])) {
      std::fprintf(stderr, "kiwi_loop_floor: %s must be a number in [%g, %g], got '%s'\n",
                   i > 4 ? "argument" : names[i - 1], i > 4 ? 0.0 : lows[i - 1], i > 4 ? 0.0 : highs[i - 1], argv[i]);
      return 2;
    }
  }
  if (busy_wait_us * 1e-6 >= 1.0 / rate_hz) {
    std::fprintf(stderr, "kiwi_loop_floor: BUSY_WAIT_US must be less than one period\n");
    return 2;
  }
  const std::string locked = realtime::lockMemory();
  bool fifo = false;
  if (priority > 0) {
    sched_param sp{};
    sp.sched_priority = static_cast<int>(priority);
    fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
  }
  realtime::prefaultStack();

  static master::MicrosecondHistogram lateness;  // 80 kB: not on the stack
  master::PeriodicSchedule schedule(1.0 / rate_hz, busy_wait_us * 1e-6);
  const double end_s = master::monotonicNow_s() + seconds;
  std::uint64_t cycles = 0, late = 0;
  while (true) {
    const double deadline = schedule.waitNext();
    const double start = master::monotonicNow_s();
    if (start > end_s) break;
    lateness.add(start - deadline);
    if (start - deadline > 250e-6) ++late;
    ++cycles;
  }
  const std::uint64_t deadlines = cycles + schedule.overruns();
  std::printf(
      "{\"rate_hz\": %g, \"seconds\": %g, \"sched_fifo\": %s, \"memory_locked\": %s, \"busy_wait_us\": %g, "
      "\"deadlines\": %llu, \"skipped\": %llu, \"fraction_within_250us\": %.6f, \"lateness_p50_us\": %ld, "
      "\"lateness_p99_us\": %ld, \"lateness_p999_us\": %ld, \"lateness_max_us\": %ld}\n",
      rate_hz, seconds, fifo ? "true" : "false", locked.empty() ? "true" : "false", busy_wait_us,
      static_cast<unsigned long long>(deadlines), static_cast<unsigned long long>(schedule.overruns()),
      deadlines ? static_cast<double>(cycles - late) / static_cast<double>(deadlines) : 0.0,
      lateness.percentile_us(0.5), lateness.percentile_us(0.99), lateness.percentile_us(0.999), lateness.max_us());
  return 0;
}

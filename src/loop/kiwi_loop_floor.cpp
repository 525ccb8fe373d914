// The platform's floor for the control loop's start jitter (docs/node.md "Timing").
//   kiwi_loop_floor [RATE_HZ] [SECONDS] [RT_PRIORITY] [BUSY_WAIT_US] [WORK_US]
//   (defaults 1000 60 80 100 15)
// The node's own waiting method (PeriodicSchedule, SCHED_FIFO, mlockall, pre-faulted stack)
// with a fixed piece of arithmetic in the cycle instead of the node's work, calibrated to
// take WORK_US at the median (the node's cycle median at 1 kHz is ~14 µs): its start
// lateness and the spread of that fixed work's duration are what the machine allows any
// loop, so a node figure close to them is the platform's, not the node's. Deadlines
// skipped in a stall count as late, as in the node. Prints one JSON line; exit 2 on a bad
// argument.
#include <sched.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "kiwi_controller/loop/loop_timing.hpp"
#include "kiwi_controller/loop/realtime.hpp"
#include "kiwi_controller/common/cli_help.hpp"

namespace {

// A fixed amount of pure arithmetic (no memory traffic, no system calls): its duration
// varies only with what the platform does to the CPU.
double fixedWork(long iterations, double seed) {
  double x = seed;
  for (long i = 0; i < iterations; ++i) x = x * 1.0000001 + 1e-9;
  return x;
}

// Iterations that take `work_us` at the median of 201 trials.
long calibrate(double work_us) {
  if (work_us <= 0.0) return 0;
  long iterations = 1000;
  for (int round = 0; round < 4; ++round) {
    static double trial_us[201];
    for (double& t : trial_us) {
      const double start = kiwi_controller::master::monotonicNow_s();
      volatile double sink = fixedWork(iterations, 1.0);
      (void)sink;
      t = 1e6 * (kiwi_controller::master::monotonicNow_s() - start);
    }
    std::nth_element(trial_us, trial_us + 100, trial_us + 201);
    iterations = std::max(1L, static_cast<long>(iterations * work_us / std::max(trial_us[100], 1e-3)));
  }
  return iterations;
}

const char* const kUsage =
    "usage: kiwi_loop_floor [RATE_HZ] [SECONDS] [RT_PRIORITY] [BUSY_WAIT_US] [WORK_US]   (defaults 1000 60 80 100 15)\n"
    "  The platform's floor for the control loop's start jitter: the node's schedule\n"
    "  (PeriodicSchedule, SCHED_FIFO, locked memory) with WORK_US of fixed arithmetic as the\n"
    "  cycle's work. Prints one JSON line (lateness and work percentiles); exit 2 on a bad\n"
    "  argument. More in docs/node.md \"The platform's floor\".\n";

bool parse(const char* text, double low, double high, double& out) {
  char* end = nullptr;
  out = std::strtod(text, &end);
  return end != text && *end == '\0' && out >= low && out <= high;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace kiwi_controller;
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  double rate_hz = 1000, seconds = 60, priority = 80, busy_wait_us = 100, work_us = 15;
  const char* names[] = {"RATE_HZ", "SECONDS", "RT_PRIORITY", "BUSY_WAIT_US", "WORK_US"};
  double* values[] = {&rate_hz, &seconds, &priority, &busy_wait_us, &work_us};
  const double lows[] = {1, 0.1, 0, 0, 0}, highs[] = {10000, 3600, 99, 1000, 1000};
  constexpr int kArgs = 5;
  for (int i = 1; i < argc; ++i) {
    if (i > kArgs || !parse(argv[i], lows[i - 1], highs[i - 1], *values[i - 1])) {
      if (i > kArgs) std::fprintf(stderr, "kiwi_loop_floor: at most %d arguments, got '%s' as number %d\n", kArgs, argv[i], i);
      else std::fprintf(stderr, "kiwi_loop_floor: %s must be a number in [%g, %g], got '%s'\n", names[i - 1], lows[i - 1], highs[i - 1], argv[i]);
      return 2;
    }
  }
  if ((busy_wait_us + work_us) * 1e-6 >= 1.0 / rate_hz) {
    std::fprintf(stderr, "kiwi_loop_floor: BUSY_WAIT_US + WORK_US must be less than one period\n");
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
  const long iterations = calibrate(work_us);

  static master::MicrosecondHistogram lateness, work;  // 80 kB each: not on the stack
  master::PeriodicSchedule schedule(1.0 / rate_hz, busy_wait_us * 1e-6);
  const double end_s = master::monotonicNow_s() + seconds;
  std::uint64_t cycles = 0, late = 0;
  while (true) {
    const double deadline = schedule.waitNext();
    const double start = master::monotonicNow_s();
    if (start > end_s) break;
    volatile double sink = fixedWork(iterations, start);
    (void)sink;
    work.add(master::monotonicNow_s() - start);
    lateness.add(start - deadline);
    if (start - deadline > 250e-6) ++late;
    ++cycles;
  }
  const std::uint64_t deadlines = cycles + schedule.overruns();
  std::printf(
      "{\"rate_hz\": %g, \"seconds\": %g, \"sched_fifo\": %s, \"memory_locked\": %s, \"busy_wait_us\": %g, "
      "\"deadlines\": %llu, \"skipped\": %llu, \"fraction_within_250us\": %.6f, \"lateness_p50_us\": %ld, "
      "\"lateness_p99_us\": %ld, \"lateness_p999_us\": %ld, \"lateness_max_us\": %ld, \"work_us\": %g, "
      "\"work_p50_us\": %ld, \"work_p99_us\": %ld, \"work_max_us\": %ld}\n",
      rate_hz, seconds, fifo ? "true" : "false", locked.empty() ? "true" : "false", busy_wait_us,
      static_cast<unsigned long long>(deadlines), static_cast<unsigned long long>(schedule.overruns()),
      deadlines ? static_cast<double>(cycles - late) / static_cast<double>(deadlines) : 0.0,
      lateness.percentile_us(0.5), lateness.percentile_us(0.99), lateness.percentile_us(0.999), lateness.max_us(),
      work_us, work.percentile_us(0.5), work.percentile_us(0.99), work.max_us());
  return 0;
}

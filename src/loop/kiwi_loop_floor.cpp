// The platform's floor for the control loop's start jitter (docs/node.md "Timing").
//   kiwi_loop_floor [RATE_HZ] [SECONDS] [RT_PRIORITY] [BUSY_WAIT_US] [WORK_US]
//   (defaults 1000 60 80 100 15)
// The node's own loop (ControlLoop: PeriodicSchedule, SCHED_FIFO, mlockall, pre-faulted stack,
// the same statistics) with a fixed piece of arithmetic as the cycle's work, calibrated to
// take WORK_US at the median (the node's cycle median at 1 kHz is ~14 µs): its start
// lateness and the spread of that fixed work's duration are what the machine allows any
// loop, so a node figure close to them is the platform's, not the node's. Deadlines
// skipped in a stall count as late, as in the node. Prints one JSON line; exit 2 on a bad
// argument.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "kiwi_controller/loop/control_loop.hpp"
#include "kiwi_controller/loop/realtime.hpp"
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/loop/timing_report.hpp"

namespace {

using kiwi_controller::loop::monotonicNow_s;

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
      const double start = monotonicNow_s();
      volatile double sink = fixedWork(iterations, 1.0);
      (void)sink;
      t = 1e6 * (monotonicNow_s() - start);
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
class FixedWork final : public kiwi_controller::loop::CycleWork {
 public:
  explicit FixedWork(long iterations) : iterations_(iterations) {}
  void cycle(double start_s, kiwi_controller::loop::CycleTiming&) override {
    volatile double sink = fixedWork(iterations_, start_s);
    (void)sink;
  }

 private:
  long iterations_;
};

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
  const bool memory_locked = loop::lockMemory().empty();
  loop::RealtimeConfig realtime;
  realtime.priority = static_cast<int>(priority);
  const loop::RealtimeStatus status = loop::enterRealtime(realtime);
  FixedWork work(calibrate(work_us));
  loop::ControlLoop control_loop({rate_hz, busy_wait_us * 1e-6});
  const std::atomic<bool> keep_running{true};
  control_loop.run(work, keep_running, monotonicNow_s() + seconds);

  const loop::LoopStats& stats = control_loop.stats();
  JsonObject json;
  json.number("rate_hz", rate_hz)
      .number("seconds", seconds)
      .boolean("sched_fifo", status.sched_fifo)
      .boolean("memory_locked", memory_locked)
      .number("busy_wait_us", busy_wait_us)
      .number("deadlines", static_cast<double>(stats.deadlines()))
      .number("skipped", static_cast<double>(stats.skipped()))
      .number("fraction_within_250us", stats.fractionWithin250us());
  loop::addHistogram(json, "lateness", stats.lateness, loop::kWithP999 | loop::kWithMax);
  json.number("work_us", work_us);
  loop::addHistogram(json, "work", stats.work, loop::kWithMax);
  std::printf("%s\n", json.line().c_str());
  return 0;
}

// The loop's timing report: the JSON the node writes at shutdown (timing_report_path;
// test/node/benchmark.sh and scripts/perf_report.sh read its keys) and its one-line summary.
#pragma once

#include "kiwi_controller/common/json_writer.hpp"
#include "kiwi_controller/loop/control_loop.hpp"
#include "kiwi_controller/loop/realtime.hpp"

#include <string>

namespace kiwi_controller {
namespace loop {

/// Which statistics of a histogram addHistogram writes besides `<name>_p50_us` and `<name>_p99_us`.
enum HistogramKeys : unsigned {
  kP50P99 = 0,
  kWithCount = 1u << 0,  ///< <name>_count
  kWithP999 = 1u << 1,   ///< <name>_p999_us
  kWithMax = 1u << 2,    ///< <name>_max_us
};
void addHistogram(JsonObject& json, const std::string& name, const MicrosecondHistogram& histogram, unsigned keys);

/// How the loop ran, as it took effect.
struct LoopRunInfo {
  double rate_hz = 0.0;
  double busy_wait_s = 0.0;
  bool memory_locked = false;
  RealtimeStatus realtime;
};

/// Every key of the node's timing report: rate, cycles, start lateness and the fraction
/// within 250 µs (skipped deadlines count as late), the work and its parts, cmd_vel → CAN,
/// what took effect (SCHED_FIFO, mlockall, CPU, busy-wait) and the process's max RSS.
JsonObject timingReport(const LoopStats& stats, const LoopRunInfo& info);

/// "timing: rate 1000 Hz, cycles …, start lateness p50 … us …" for the log.
std::string timingSummary(const LoopStats& stats, double rate_hz);

}  // namespace loop
}  // namespace kiwi_controller

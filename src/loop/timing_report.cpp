#include "kiwi_controller/loop/timing_report.hpp"

#include <sys/resource.h>

#include <cstdio>

namespace kiwi_controller {
namespace loop {

void addHistogram(JsonObject& json, const std::string& name, const MicrosecondHistogram& histogram, unsigned keys) {
  const Percentiles p = percentiles(histogram);
  if (keys & kWithCount) json.number(name + "_count", static_cast<double>(p.count));
  json.number(name + "_p50_us", static_cast<double>(p.p50_us));
  json.number(name + "_p99_us", static_cast<double>(p.p99_us));
  if (keys & kWithP999) json.number(name + "_p999_us", static_cast<double>(p.p999_us));
  if (keys & kWithMax) json.number(name + "_max_us", static_cast<double>(p.max_us));
}

JsonObject timingReport(const LoopStats& stats, const LoopRunInfo& info) {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  JsonObject json;
  json.number("control_rate_hz", info.rate_hz).number("cycles", static_cast<double>(stats.cycles()));
  addHistogram(json, "lateness", stats.lateness, kWithP999 | kWithMax);
  json.number("fraction_within_250us", stats.fractionWithin250us());
  addHistogram(json, "work", stats.work, kWithMax);
  addHistogram(json, "cmd_latency", stats.cmd_latency, kWithCount | kWithMax);
  json.number("max_rss_kB", static_cast<double>(usage.ru_maxrss))
      .boolean("sched_fifo", info.realtime.sched_fifo)
      .boolean("memory_locked", info.memory_locked)
      .number("loop_cpu", info.realtime.pinned_cpu)
      .number("busy_wait_us", info.busy_wait_s * 1e6)
      .number("deadlines_skipped", static_cast<double>(stats.skipped()))
      .number("late_250us", static_cast<double>(stats.late250us()));
  addHistogram(json, "poll", stats.poll, kP50P99);
  addHistogram(json, "compute", stats.compute, kP50P99);
  addHistogram(json, "send", stats.send, kP50P99);
  addHistogram(json, "transport", stats.transport, kWithMax);
  addHistogram(json, "master", stats.master, kP50P99);
  addHistogram(json, "other", stats.other, kWithMax);
  addHistogram(json, "own_compute", stats.own_compute, kWithP999 | kWithMax);
  return json;
}

std::string timingSummary(const LoopStats& stats, double rate_hz) {
  const Percentiles lateness = percentiles(stats.lateness), work = percentiles(stats.work);
  const Percentiles cmd = percentiles(stats.cmd_latency), own = percentiles(stats.own_compute);
  char line[512];
  std::snprintf(line, sizeof line,
                "timing: rate %.0f Hz, cycles %llu, start lateness p50 %ld us p99 %ld us p99.9 %ld us max %ld us, "
                "within 250 us %.4f %%, work p50 %ld us p99 %ld us max %ld us (own compute p99 %ld us), "
                "cmd_vel->CAN n %llu p50 %ld us p99 %ld us max %ld us",
                rate_hz, static_cast<unsigned long long>(stats.cycles()), lateness.p50_us, lateness.p99_us,
                lateness.p999_us, lateness.max_us, 100.0 * (1.0 - stats.lateFraction()), work.p50_us, work.p99_us,
                work.max_us, own.p99_us, static_cast<unsigned long long>(cmd.count), cmd.p50_us, cmd.p99_us,
                cmd.max_us);
  return line;
}

}  // namespace loop
}  // namespace kiwi_controller

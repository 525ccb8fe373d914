#include "kiwi_controller/loop/control_loop.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace loop {

Percentiles percentiles(const MicrosecondHistogram& h) {
  Percentiles p;
  p.count = h.count();
  if (p.count == 0) return p;
  p.p50_us = h.percentile_us(0.5);
  p.p99_us = h.percentile_us(0.99);
  p.p999_us = h.percentile_us(0.999);
  p.max_us = h.max_us();
  return p;
}

void LoopStats::record(double deadline_s, double start_s, double end_s, const CycleTiming& timing,
                       std::uint64_t skipped_total) {
  const double work_s = end_s - start_s;
  lateness.add(start_s - deadline_s);
  work.add(work_s);
  if (timing.poll_s >= 0.0) poll.add(timing.poll_s);
  if (timing.compute_s >= 0.0) compute.add(timing.compute_s);
  if (timing.send_s >= 0.0) send.add(timing.send_s);
  transport.add(timing.transport_s);
  if (timing.poll_s >= 0.0 && timing.send_s >= 0.0) master.add(timing.poll_s + timing.send_s - timing.transport_s);
  if (timing.poll_s >= 0.0 && timing.compute_s >= 0.0 && timing.send_s >= 0.0) {
    const double parts_s = timing.poll_s + timing.compute_s + timing.send_s;
    own_compute.add(parts_s - timing.transport_s);
    other.add(work_s - parts_s);
  } else {
    own_compute.add(work_s - timing.transport_s);
  }
  if (timing.command_receipt_s >= 0.0) cmd_latency.add(end_s - timing.command_receipt_s);
  if (start_s - deadline_s > kLateThreshold_s) late_250us_.fetch_add(1, std::memory_order_relaxed);
  skipped_.store(skipped_total, std::memory_order_relaxed);
  cycles_.fetch_add(1, std::memory_order_relaxed);
}

double LoopStats::lateFraction() const {
  const std::uint64_t skipped_now = skipped();
  const std::uint64_t total = cycles() + skipped_now;
  return total ? static_cast<double>(late250us() + skipped_now) / static_cast<double>(total) : 0.0;
}

double LoopStats::fractionWithin250us() const { return deadlines() ? 1.0 - lateFraction() : std::nan(""); }

LoopSummary LoopStats::summary() const {
  LoopSummary s;
  s.cycles = cycles();
  s.late_250us = late250us();
  s.skipped = skipped();
  s.late_fraction = lateFraction();
  s.lateness = percentiles(lateness);
  s.work = percentiles(work);
  s.cmd_latency = percentiles(cmd_latency);
  return s;
}

ControlLoop::ControlLoop(const LoopConfig& config, Clock& clock)
    : config_(config), clock_(clock), stats_(std::make_unique<LoopStats>()) {}

void ControlLoop::run(CycleWork& work, const std::atomic<bool>& keep_running, double stop_at_s) {
  PeriodicSchedule schedule(1.0 / config_.rate_hz, config_.busy_wait_s, clock_);
  const double period_s = 1.0 / config_.rate_hz;
  while (keep_running.load(std::memory_order_relaxed)) {
    const std::uint64_t skipped_before = schedule.overruns();
    const double deadline_s = schedule.waitNext([&work] { work.prepare(); });
    const double start_s = clock_.now_s();
    if (start_s > stop_at_s) {
      // A stall carried the wait past the stop: the deadlines up to the stop that no cycle
      // started for (the one just reached and those the wait skipped after it) are missed.
      if (deadline_s <= stop_at_s) {
        const std::uint64_t skipped_in_wait = schedule.overruns() - skipped_before;
        const auto before_stop = static_cast<std::uint64_t>(std::floor((stop_at_s - deadline_s) / period_s));
        stats_->recordSkipped(skipped_before + 1 + std::min(skipped_in_wait, before_stop));
      }
      break;
    }
    CycleTiming timing;
    work.cycle(start_s, timing);
    const double end_s = clock_.now_s();
    stats_->record(deadline_s, start_s, end_s, timing, schedule.overruns());
    work.afterCycle(stats_->cycles());
  }
}

}  // namespace loop
}  // namespace kiwi_controller

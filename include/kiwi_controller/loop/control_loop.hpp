// The control loop, ROS-free (docs/node.md "Timing"): waits for each absolute deadline
// (PeriodicSchedule), runs the cycle's work (a CycleWork: the node's drive cycle, or
// kiwi_loop_floor's fixed arithmetic), records its statistics and lets the work hand its
// results to other threads. Nothing in run() allocates, blocks on a lock or logs.
#pragma once

#include "kiwi_controller/loop/loop_timing.hpp"

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>

namespace kiwi_controller {
namespace loop {

/// A cycle starting later than this after its deadline is late (the node's jitter target).
constexpr double kLateThreshold_s = 250e-6;

/// What a cycle's work reports about itself.
struct CycleTiming {
  /// The work's parts: reading the bus, the computation between, writing the frames
  /// (steady-clock durations). < 0: not measured.
  double poll_s = -1.0, compute_s = -1.0, send_s = -1.0;
  /// Time inside the transport's calls (system calls; a part of poll and send).
  double transport_s = 0.0;
  /// ≥ 0: this cycle wrote the frames of a new command received at this steady time.
  double command_receipt_s = -1.0;
};

/// The work of one cycle, run by ControlLoop::run in the loop's thread.
class CycleWork {
 public:
  /// The cycle that started at steady time `start_s`; fills `timing`. Must not allocate or block.
  virtual void cycle(double start_s, CycleTiming& timing) = 0;
  /// After the cycle's statistics, outside its measured work: hand results to other threads
  /// (e.g. SnapshotExchange::tryPublish). `cycles` counts this one.
  virtual void afterCycle(std::uint64_t cycles) { (void)cycles; }
  /// Inside the busy-wait before a deadline (LoopConfig::busy_wait_s > 0; not when the
  /// wake-up came less than 20 µs before the deadline): work whose only effect is to bring
  /// the next cycle's code and data into the caches. Must not allocate, block or change
  /// what the next cycle computes.
  virtual void prepare() {}

 protected:
  ~CycleWork() = default;
};

/// Percentiles of one histogram [µs]; −1 when it has no samples.
struct Percentiles {
  std::uint64_t count = 0;
  long p50_us = -1, p99_us = -1, p999_us = -1, max_us = -1;
};
Percentiles percentiles(const MicrosecondHistogram& histogram);

/// A copy of the loop's counters and percentiles, for diagnostics.
struct LoopSummary {
  std::uint64_t cycles = 0;
  std::uint64_t late_250us = 0;  ///< cycles that started > 250 µs after their deadline
  std::uint64_t skipped = 0;     ///< deadlines no cycle started for (stalls longer than a period)
  double late_fraction = 0.0;    ///< (late + skipped) / deadlines; 0 before the first
  Percentiles lateness, work, cmd_latency;
};

/// The loop's statistics: written by the loop's thread only (wait-free), read from any.
class LoopStats {
 public:
  /// One cycle: started at `start_s` for `deadline_s`, its work ended at `end_s`;
  /// `skipped_total` = the schedule's skipped deadlines so far.
  void record(double deadline_s, double start_s, double end_s, const CycleTiming& timing,
              std::uint64_t skipped_total);

  /// The run stopped in a wait: `skipped_total` deadlines up to the stop had no cycle.
  void recordSkipped(std::uint64_t skipped_total) { skipped_.store(skipped_total, std::memory_order_relaxed); }

  std::uint64_t cycles() const { return cycles_.load(std::memory_order_relaxed); }
  std::uint64_t late250us() const { return late_250us_.load(std::memory_order_relaxed); }
  std::uint64_t skipped() const { return skipped_.load(std::memory_order_relaxed); }
  /// Every deadline that passed: a cycle ran for it, or it was skipped.
  std::uint64_t deadlines() const { return cycles() + skipped(); }
  /// Deadlines missed (a late start or skipped) over all deadlines; 0 before the first.
  double lateFraction() const;
  /// 1 − lateFraction(); NaN (JSON null) before the first deadline.
  double fractionWithin250us() const;
  LoopSummary summary() const;

  MicrosecondHistogram lateness;     ///< cycle start − deadline
  MicrosecondHistogram work;         ///< the cycle's work (CycleWork::cycle)
  MicrosecondHistogram cmd_latency;  ///< a new command's receipt → the end of the cycle that wrote it
  MicrosecondHistogram poll, compute, send;  ///< the work's parts, as it reported them
  MicrosecondHistogram transport;    ///< inside the transport's calls
  /// What the cycle computes itself, without the transport's system calls: poll + compute +
  /// send − transport (the limiter and the master), or work − transport when the work
  /// reports no parts.
  MicrosecondHistogram own_compute;
  MicrosecondHistogram master;       ///< poll + send − transport: the master's decode/encode
  MicrosecondHistogram other;        ///< work − poll − compute − send: the rest (odometry, command read)

 private:
  std::atomic<std::uint64_t> cycles_{0}, late_250us_{0}, skipped_{0};
};

struct LoopConfig {
  double rate_hz = 100.0;
  double busy_wait_s = 0.0;  ///< spin this long before each deadline (PeriodicSchedule)
};

class ControlLoop {
 public:
  explicit ControlLoop(const LoopConfig& config, Clock& clock = monotonicClock());

  /// Runs cycles at the configured rate in the calling thread until `keep_running` is
  /// false or a cycle would start after `stop_at_s` (steady seconds).
  void run(CycleWork& work, const std::atomic<bool>& keep_running,
           double stop_at_s = std::numeric_limits<double>::infinity());

  const LoopConfig& config() const { return config_; }
  const LoopStats& stats() const { return *stats_; }

 private:
  LoopConfig config_;
  Clock& clock_;
  std::unique_ptr<LoopStats> stats_;  // ~800 kB of histograms: on the heap, allocated here
};

}  // namespace loop
}  // namespace kiwi_controller

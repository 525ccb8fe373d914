// Timing of the control loop, ROS-free: a clock (CLOCK_MONOTONIC, or a test's own),
// absolute-deadline periodic sleeping and fixed-bin histograms (no allocation after
// construction) for the loop's start lateness, its work and cmd_vel → CAN latency.
#pragma once

#include <array>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <ctime>

namespace kiwi_controller {
namespace loop {

/// Steady-clock seconds (CLOCK_MONOTONIC), the time base of the master and the node.
inline double monotonicNow_s() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// What the schedule and the loop read time from and sleep on: the real monotonic clock,
/// or a test's clock that moves only when told (deterministic lateness and stalls).
class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t now_ns() = 0;
  /// Returns at or after the absolute time `t_ns`.
  virtual void sleepUntil_ns(std::int64_t t_ns) = 0;
  double now_s() { return 1e-9 * static_cast<double>(now_ns()); }
};

class MonotonicClock final : public Clock {
 public:
  std::int64_t now_ns() override {
    timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
  }
  void sleepUntil_ns(std::int64_t t_ns) override {
    timespec t;
    t.tv_sec = static_cast<time_t>(t_ns / 1000000000);
    t.tv_nsec = static_cast<long>(t_ns % 1000000000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) == EINTR) {
    }
  }
};

/// The process's monotonic clock (stateless, shared).
inline Clock& monotonicClock() {
  static MonotonicClock clock;
  return clock;
}

/// Counts samples in 1 µs bins up to kBins µs (the last bin collects everything above).
/// add() is wait-free for one writer; percentiles are read from another thread.
class MicrosecondHistogram {
 public:
  static constexpr int kBins = 20000;
  void add(double seconds) {
    long us = static_cast<long>(seconds * 1e6 + 0.5);
    if (us < 0) us = 0;
    if (us >= kBins) us = kBins - 1;
    bins_[us].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    if (us > max_us_.load(std::memory_order_relaxed)) max_us_.store(us, std::memory_order_relaxed);
  }
  std::uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  long max_us() const { return max_us_.load(std::memory_order_relaxed); }
  /// Smallest x [µs] with at least fraction q of the samples ≤ x; −1 when empty.
  long percentile_us(double q) const {
    const std::uint64_t n = count();
    if (n == 0) return -1;
    const double target = q * static_cast<double>(n);
    std::uint64_t seen = 0;
    for (int i = 0; i < kBins; ++i) {
      seen += bins_[i].load(std::memory_order_relaxed);
      if (static_cast<double>(seen) >= target) return i;
    }
    return kBins - 1;
  }
  void reset() {
    for (auto& b : bins_) b.store(0, std::memory_order_relaxed);
    count_.store(0);
    max_us_.store(0);
  }

 private:
  std::array<std::atomic<std::uint32_t>, kBins> bins_{};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<long> max_us_{0};
};

/// Absolute-deadline periodic wait. With spin_s > 0 it sleeps until `spin_s` before the
/// deadline and then polls the clock until the deadline: the kernel's wake-up latency
/// (timer slack, a busy core finishing its time slice) is absorbed by the spin instead of
/// making the cycle late, at the price of that much CPU per period (100 µs at 1 kHz = 10 %
/// of one core). A cycle that ends after the next deadline is an overrun; the missed
/// deadlines are skipped, not made up in a burst.
class PeriodicSchedule {
 public:
  explicit PeriodicSchedule(double period_s, double spin_s = 0.0, Clock& clock = monotonicClock())
      : clock_(clock),
        period_ns_(static_cast<std::int64_t>(period_s * 1e9 + 0.5)),
        spin_ns_(static_cast<std::int64_t>(spin_s * 1e9 + 0.5)),
        next_ns_(clock.now_ns() + period_ns_) {}

  /// Waits for the next deadline; returns it in steady seconds.
  double waitNext() {
    return waitNext([] {});
  }
  /// The same; with a busy-wait, `in_spin()` runs once inside it, after the sleep, when at
  /// least kMinSpinForPrepare_ns of it remain (never when the wake-up came later).
  template <typename InSpin>
  double waitNext(InSpin&& in_spin) {
    if (spin_ns_ > 0) {
      clock_.sleepUntil_ns(next_ns_ - spin_ns_);
      std::int64_t now_ns = clock_.now_ns();
      if (now_ns < next_ns_ - kMinSpinForPrepare_ns) {
        in_spin();
        now_ns = clock_.now_ns();
      }
      while (now_ns < next_ns_) now_ns = clock_.now_ns();
    } else {
      clock_.sleepUntil_ns(next_ns_);
    }
    const double deadline = 1e-9 * static_cast<double>(next_ns_);
    next_ns_ += period_ns_;
    const std::int64_t now = clock_.now_ns();
    while (next_ns_ < now) {
      next_ns_ += period_ns_;
      overruns_.fetch_add(1, std::memory_order_relaxed);
    }
    return deadline;
  }
  static constexpr std::int64_t kMinSpinForPrepare_ns = 20000;

  /// Deadlines skipped so far (no cycle started for them).
  std::uint64_t overruns() const { return overruns_.load(std::memory_order_relaxed); }

 private:
  Clock& clock_;
  std::int64_t period_ns_;
  std::int64_t spin_ns_;
  std::int64_t next_ns_;
  std::atomic<std::uint64_t> overruns_{0};
};

}  // namespace loop

// The master, the simulator and their tests pace themselves with these under the master's
// name; they are the loop's.
namespace master {
using loop::MicrosecondHistogram;
using loop::monotonicNow_s;
using loop::PeriodicSchedule;
}  // namespace master

}  // namespace kiwi_controller

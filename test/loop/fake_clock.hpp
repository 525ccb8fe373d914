// A clock for the loop's tests that moves only when told: sleeping jumps to the wake-up
// time plus a scripted latency, each read may advance it by a step (so a busy-wait ends),
// and the work advances it by its duration. Lateness and stalls become exact numbers.
#pragma once

#include "kiwi_controller/loop/loop_timing.hpp"

#include <algorithm>
#include <cstdint>
#include <functional>

namespace kiwi_loop_test {

class FakeClock final : public kiwi_controller::loop::Clock {
 public:
  explicit FakeClock(std::int64_t start_ns = 1000000000) : now_ns_(start_ns) {}
  std::int64_t now_ns() override {
    const std::int64_t t = now_ns_;
    now_ns_ += read_step_ns;
    return t;
  }
  void sleepUntil_ns(std::int64_t t_ns) override {
    now_ns_ = std::max(now_ns_, t_ns) + (wake_latency_ns ? wake_latency_ns(sleeps_) : 0);
    ++sleeps_;
  }
  void advance_ns(std::int64_t ns) { now_ns_ += ns; }
  std::int64_t peek_ns() const { return now_ns_; }

  /// Added to every sleep; the argument counts the sleeps so far (0-based).
  std::function<std::int64_t(int)> wake_latency_ns;
  std::int64_t read_step_ns = 0;

 private:
  std::int64_t now_ns_;
  int sleeps_ = 0;
};

}  // namespace kiwi_loop_test

// Three firmware amplifiers (firmware/test/sim_amplifier.h) with DC motor models on a
// CAN transport, ticked in real time at their 1 kHz control rate by a thread: the bus
// peer of the node tests and of the latency benchmark.
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/loop/loop_timing.hpp"
#include "sim_amplifier.h"

#include <atomic>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace kiwi_test {

class RealtimeAmplifiers {
 public:
  explicit RealtimeAmplifiers(std::unique_ptr<kiwi_controller::can::Transport> transport, int count = 3)
      : transport_(std::move(transport)) {
    for (int i = 0; i < count; ++i) {
      amps_.push_back(std::make_unique<SimAmplifier>(static_cast<uint8_t>(i + 1)));
      amps_.back()->init();
    }
    thread_ = std::thread([this] { run(); });
  }
  ~RealtimeAmplifiers() {
    running_ = false;
    thread_.join();
  }
  /// Runs `f(amplifier)` between two ticks (fault injection, reading the plant).
  template <typename F>
  void with(int i, F f) {
    std::lock_guard<std::mutex> lock(mutex_);
    f(*amps_[i]);
  }

 private:
  void run() {
    kiwi_controller::master::PeriodicSchedule schedule(0.001);
    kiwi_can_frame_t f;
    while (running_) {
      schedule.waitNext();
      std::lock_guard<std::mutex> lock(mutex_);
      while (transport_->receive(f, std::chrono::microseconds(0)) == kiwi_controller::can::Status::kOk)
        for (auto& a : amps_) a->receive(f);
      for (auto& a : amps_) {
        a->run_control_ticks(1);
        for (const auto& out : a->tx) transport_->send(out);
        a->tx.clear();
      }
    }
  }
  std::unique_ptr<kiwi_controller::can::Transport> transport_;
  std::vector<std::unique_ptr<SimAmplifier>> amps_;
  std::atomic<bool> running_{true};
  std::mutex mutex_;
  std::thread thread_;
};

}  // namespace kiwi_test

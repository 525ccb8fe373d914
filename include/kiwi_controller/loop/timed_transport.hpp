// A can::Transport that forwards to another and adds up the time spent inside its send
// and receive calls: the loop's timing report separates the transport's system calls from
// what a cycle computes itself (the limiter, the master's encoding and decoding).
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/loop/loop_timing.hpp"

namespace kiwi_controller {
namespace loop {

class TimedTransport final : public can::Transport {
 public:
  /// `inner` must outlive this. send/receive from one thread (the loop's).
  explicit TimedTransport(can::Transport& inner, Clock& clock = monotonicClock()) : inner_(inner), clock_(clock) {}

  can::Status send(const kiwi_can_frame_t& frame) override {
    const std::int64_t start = clock_.now_ns();
    const can::Status status = inner_.send(frame);
    spent_ns_ += clock_.now_ns() - start;
    return status;
  }
  can::Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override {
    const std::int64_t start = clock_.now_ns();
    const can::Status status = inner_.receive(out, timeout);
    spent_ns_ += clock_.now_ns() - start;
    return status;
  }
  // A batch is timed as one call: two clock reads per cycle's frames, not per frame.
  int sendBatch(const kiwi_can_frame_t* frames, int count, can::Status* statuses) override {
    const std::int64_t start = clock_.now_ns();
    const int sent = inner_.sendBatch(frames, count, statuses);
    spent_ns_ += clock_.now_ns() - start;
    return sent;
  }
  int receiveBatch(kiwi_can_frame_t* out, int capacity) override {
    const std::int64_t start = clock_.now_ns();
    const int count = inner_.receiveBatch(out, capacity);
    spent_ns_ += clock_.now_ns() - start;
    return count;
  }
  int pollFd() const override { return inner_.pollFd(); }
  std::string describe() const override { return inner_.describe(); }
  can::TransportStats stats() const override { return inner_.stats(); }

  /// Seconds spent inside `inner`'s send and receive since the previous call.
  double takeSpent_s() {
    const std::int64_t spent = spent_ns_;
    spent_ns_ = 0;
    return 1e-9 * static_cast<double>(spent);
  }

 private:
  can::Transport& inner_;
  Clock& clock_;
  std::int64_t spent_ns_ = 0;
};

}  // namespace loop
}  // namespace kiwi_controller

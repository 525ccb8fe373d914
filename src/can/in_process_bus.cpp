#include "kiwi_controller/can/in_process_bus.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <vector>

#include "kiwi_controller/can/queue_signal.h"
#include "kiwi_controller/can/wire_model.h"

namespace kiwi_controller {
namespace can {

class InProcessEndpoint;

struct InProcessBus::State {
  std::mutex mutex;
  std::vector<InProcessEndpoint*> endpoints;
  uint64_t next_endpoint_number = 1;
  // With a bitrate: the one wire all endpoints share, on the bus's clock.
  std::unique_ptr<WireBus> wire;
  int64_t now_ns = 0;
  uint64_t frames_delivered = 0;
  int64_t busy_ns = 0;

  // Called with mutex held: hands `frame` to every endpoint but the sender's.
  void deliverToAllBut(uint64_t sender_number, const CanFdFrame& frame);
  void deliverDue();
};

class InProcessEndpoint : public Transport {
 public:
  InProcessEndpoint(std::shared_ptr<InProcessBus::State> state, uint64_t number)
      : state_(std::move(state)), number_(number), event_fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}

  ~InProcessEndpoint() override {
    {
      std::lock_guard<std::mutex> lock(state_->mutex);
      auto& endpoints = state_->endpoints;
      endpoints.erase(std::remove(endpoints.begin(), endpoints.end(), this), endpoints.end());
    }
    if (event_fd_ >= 0) ::close(event_fd_);
  }

  Status send(const kiwi_can_frame_t& frame) override {
    if (validateFrame(frame) != Status::kOk) {
      bump(counters_.invalid_frames_rejected);
      return Status::kInvalidFrame;
    }
    return post(toFdFrame(frame));
  }

  Status sendFd(const CanFdFrame& frame) override {
    if (!isValidFdFrame(frame)) {
      bump(counters_.invalid_frames_rejected);
      return Status::kInvalidFrame;
    }
    return post(frame);
  }

  Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override {
    CanFdFrame frame;
    const Status status = take(frame, timeout, false);
    if (status == Status::kOk) toClassicFrame(frame, &out);
    return status;
  }

  Status receiveFd(CanFdFrame& out, std::chrono::microseconds timeout) override { return take(out, timeout, true); }

  bool carriesFd() const override { return true; }

  int pollFd() const override { return event_fd_; }

  std::string describe() const override { return "in-process bus endpoint " + std::to_string(number_); }

  uint64_t number() const { return number_; }

  // Called with the bus mutex held. A full queue drops the frame at this receiver
  // only, like a socket whose receive buffer overflows.
  void deliver(const CanFdFrame& frame) {
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      if (queued_ == queue_.size()) {
        bump(counters_.receive_overflow_dropped);
        return;
      }
      queue_[(head_ + queued_) % queue_.size()] = frame;
      ++queued_;
      detail::signalReadable(event_fd_);
    }
    receivable_.notify_one();
  }

 private:
  Status post(const CanFdFrame& frame) {
    {
      std::lock_guard<std::mutex> lock(state_->mutex);
      if (state_->wire) {
        if (!wireOffer(*state_->wire, frame, state_->now_ns, number_)) {
          bump(counters_.send_errors);
          bump(counters_.send_no_buffer);
          return Status::kNoBufferSpace;
        }
      } else {
        state_->deliverToAllBut(number_, frame);
      }
    }
    bump(counters_.frames_sent);
    return Status::kOk;
  }

  Status take(CanFdFrame& out, std::chrono::microseconds timeout, bool accept_fd) {
    std::unique_lock<std::mutex> lock(queue_mutex_);
    for (;;) {
      if (!detail::waitFor(receivable_, lock, timeout, [this] { return queued_ > 0; })) {
        return timeout.count() == 0 ? Status::kWouldBlock : Status::kTimeout;
      }
      const CanFdFrame frame = queue_[head_];
      head_ = (head_ + 1) % queue_.size();
      --queued_;
      if (queued_ == 0) detail::clearReadable(event_fd_);
      if (!accept_fd && (frame.flags & kFdFlagFd)) {
        bump(counters_.fd_frames_skipped);
        continue;
      }
      out = frame;
      if (out.flags & KIWI_CAN_FLAG_ERROR) bump(counters_.error_frames_received);
      bump(counters_.frames_received);
      return Status::kOk;
    }
  }

  std::shared_ptr<InProcessBus::State> state_;
  uint64_t number_;
  int event_fd_;
  std::mutex queue_mutex_;
  std::condition_variable receivable_;
  std::array<CanFdFrame, InProcessBus::kQueueCapacity> queue_{};  // fixed ring: no allocation per frame
  std::size_t head_ = 0;
  std::size_t queued_ = 0;
};

void InProcessBus::State::deliverToAllBut(uint64_t sender_number, const CanFdFrame& frame) {
  for (InProcessEndpoint* endpoint : endpoints) {
    if (endpoint->number() != sender_number) endpoint->deliver(frame);
  }
}

void InProcessBus::State::deliverDue() {
  wireAdvance(*wire, now_ns);
  WireEntry entry;
  while (wirePopDue(*wire, now_ns, &entry)) {
    ++frames_delivered;
    busy_ns += entry.end_ns - entry.start_ns;
    deliverToAllBut(entry.sender, entry.frame);
  }
}

InProcessBus::InProcessBus() : state_(std::make_shared<State>()) {}

InProcessBus::InProcessBus(const InProcessBusTiming& timing) : state_(std::make_shared<State>()) {
  if (timing.bitrate_bps > 0.0) {
    state_->wire = std::make_unique<WireBus>(
        makeWireBus(timing.bitrate_bps, timing.worst_case_stuffing, timing.data_bitrate_bps));
    state_->wire->idle_at_ns = 0;
  }
}

InProcessBus::~InProcessBus() = default;

std::unique_ptr<Transport> InProcessBus::connect() {
  std::lock_guard<std::mutex> lock(state_->mutex);
  auto endpoint = std::make_unique<InProcessEndpoint>(state_, state_->next_endpoint_number++);
  state_->endpoints.push_back(endpoint.get());
  return endpoint;
}

void InProcessBus::advanceTo(int64_t now_ns) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  if (now_ns > state_->now_ns) state_->now_ns = now_ns;
  if (state_->wire) state_->deliverDue();
}

int64_t InProcessBus::nowNs() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->now_ns;
}

int64_t InProcessBus::nextWireEventNs() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->wire ? wireNextEventNs(*state_->wire) : INT64_MAX;
}

InProcessBusLoad InProcessBus::load() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  InProcessBusLoad out;
  out.frames_delivered = state_->frames_delivered;
  out.busy_ns = state_->busy_ns;
  out.wire_overflow_dropped = state_->wire ? state_->wire->overflow_dropped : 0;
  out.now_ns = state_->now_ns;
  return out;
}

}  // namespace can
}  // namespace kiwi_controller

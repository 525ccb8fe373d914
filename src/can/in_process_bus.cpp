#include "kiwi_controller/can/in_process_bus.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <vector>

#include "kiwi_controller/can/queue_signal.h"

namespace kiwi_controller {
namespace can {

class InProcessEndpoint;

struct InProcessBus::State {
  std::mutex mutex;
  std::vector<InProcessEndpoint*> endpoints;
  uint64_t next_endpoint_number = 1;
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
    {
      std::lock_guard<std::mutex> lock(state_->mutex);
      for (InProcessEndpoint* endpoint : state_->endpoints) {
        if (endpoint != this) endpoint->deliver(frame);
      }
    }
    bump(counters_.frames_sent);
    return Status::kOk;
  }

  Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override {
    std::unique_lock<std::mutex> lock(queue_mutex_);
    if (!detail::waitFor(receivable_, lock, timeout, [this] { return queued_ > 0; })) {
      return timeout.count() == 0 ? Status::kWouldBlock : Status::kTimeout;
    }
    out = queue_[head_];
    head_ = (head_ + 1) % queue_.size();
    --queued_;
    if (queued_ == 0) detail::clearReadable(event_fd_);
    if (out.flags & KIWI_CAN_FLAG_ERROR) bump(counters_.error_frames_received);
    bump(counters_.frames_received);
    return Status::kOk;
  }

  int pollFd() const override { return event_fd_; }

  std::string describe() const override { return "in-process bus endpoint " + std::to_string(number_); }

  // Called with the bus mutex held. A full queue drops the frame at this receiver
  // only, like a socket whose receive buffer overflows.
  void deliver(const kiwi_can_frame_t& frame) {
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
  std::shared_ptr<InProcessBus::State> state_;
  uint64_t number_;
  int event_fd_;
  std::mutex queue_mutex_;
  std::condition_variable receivable_;
  std::array<kiwi_can_frame_t, InProcessBus::kQueueCapacity> queue_{};  // fixed ring: no allocation per frame
  std::size_t head_ = 0;
  std::size_t queued_ = 0;
};

InProcessBus::InProcessBus() : state_(std::make_shared<State>()) {}
InProcessBus::~InProcessBus() = default;

std::unique_ptr<Transport> InProcessBus::connect() {
  std::lock_guard<std::mutex> lock(state_->mutex);
  auto endpoint = std::make_unique<InProcessEndpoint>(state_, state_->next_endpoint_number++);
  state_->endpoints.push_back(endpoint.get());
  return endpoint;
}

}  // namespace can
}  // namespace kiwi_controller

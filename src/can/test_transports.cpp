#include "kiwi_controller/can/test_transports.h"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace kiwi_controller {
namespace can {

namespace {

// The eventfd mirrors "queue not empty" so pollFd() works like a socket's.
void signalReadable(int event_fd) {
  const uint64_t one = 1;
  ssize_t ignored = ::write(event_fd, &one, sizeof(one));
  (void)ignored;
}
void clearReadable(int event_fd) {
  uint64_t value = 0;
  ssize_t ignored = ::read(event_fd, &value, sizeof(value));  // non-blocking; resets the counter
  (void)ignored;
}

template <typename Predicate>
bool waitFor(std::condition_variable& condition, std::unique_lock<std::mutex>& lock,
             std::chrono::microseconds timeout, Predicate ready) {
  if (timeout.count() < 0) {
    condition.wait(lock, ready);
    return true;
  }
  return condition.wait_for(lock, timeout, ready);
}

}  // namespace

// ---------------------------------------------------------------- InProcessBus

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
    if (!waitFor(receivable_, lock, timeout, [this] { return queued_ > 0; })) {
      return timeout.count() == 0 ? Status::kWouldBlock : Status::kTimeout;
    }
    out = queue_[head_];
    head_ = (head_ + 1) % queue_.size();
    --queued_;
    if (queued_ == 0) clearReadable(event_fd_);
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
      signalReadable(event_fd_);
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

// ----------------------------------------------------------- ScriptedTransport

ScriptedTransport::ScriptedTransport() : event_fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}

ScriptedTransport::~ScriptedTransport() {
  if (event_fd_ >= 0) ::close(event_fd_);
}

void ScriptedTransport::expectSend(const kiwi_can_frame_t& expected, std::vector<kiwi_can_frame_t> replies) {
  std::lock_guard<std::mutex> lock(mutex_);
  expectations_.push_back(Expectation{expected, std::move(replies)});
}

void ScriptedTransport::injectReceive(const kiwi_can_frame_t& frame) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pushReceiveLocked(frame);
  }
  receivable_.notify_all();
}

void ScriptedTransport::pushReceiveLocked(const kiwi_can_frame_t& frame) {
  receive_queue_.push_back(frame);
  signalReadable(event_fd_);
}

Status ScriptedTransport::send(const kiwi_can_frame_t& frame) {
  if (validateFrame(frame) != Status::kOk) {
    bump(counters_.invalid_frames_rejected);
    return Status::kInvalidFrame;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (expectations_.empty()) {
      failures_.push_back("unexpected send of " + formatFrame(frame) + " (script finished)");
      bump(counters_.send_errors);
      return Status::kError;
    }
    const Expectation& next = expectations_.front();
    if (!framesEqual(next.expected, frame)) {
      failures_.push_back("sent " + formatFrame(frame) + ", script expected " + formatFrame(next.expected));
      bump(counters_.send_errors);
      return Status::kError;
    }
    for (const kiwi_can_frame_t& reply : next.replies) pushReceiveLocked(reply);
    expectations_.pop_front();
  }
  bump(counters_.frames_sent);
  receivable_.notify_all();
  return Status::kOk;
}

Status ScriptedTransport::receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!waitFor(receivable_, lock, timeout, [this] { return !receive_queue_.empty(); })) {
    return timeout.count() == 0 ? Status::kWouldBlock : Status::kTimeout;
  }
  out = receive_queue_.front();
  receive_queue_.pop_front();
  if (receive_queue_.empty()) clearReadable(event_fd_);
  if (out.flags & KIWI_CAN_FLAG_ERROR) bump(counters_.error_frames_received);
  bump(counters_.frames_received);
  return Status::kOk;
}

std::size_t ScriptedTransport::pendingExpectations() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return expectations_.size();
}

std::size_t ScriptedTransport::pendingReceives() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return receive_queue_.size();
}

std::vector<std::string> ScriptedTransport::failures() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return failures_;
}

bool ScriptedTransport::complete() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return expectations_.empty() && failures_.empty() && receive_queue_.empty();
}

}  // namespace can
}  // namespace kiwi_controller

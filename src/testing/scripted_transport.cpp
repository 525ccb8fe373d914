#include "kiwi_controller/testing/scripted_transport.h"

#include <algorithm>
#include <cstdio>

#include "kiwi_controller/can/queue_signal.h"

namespace kiwi_controller {
namespace can {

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
  detail::signalReadable(event_fd_);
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
  if (!detail::waitFor(receivable_, lock, timeout, [this] { return !receive_queue_.empty(); })) {
    return timeout.count() == 0 ? Status::kWouldBlock : Status::kTimeout;
  }
  out = receive_queue_.front();
  receive_queue_.pop_front();
  if (receive_queue_.empty()) detail::clearReadable(event_fd_);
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

// ScriptedTransport: a test double of the CAN transport — a script of expected sent
// frames, each answered with reply frames (like ros_canopen's dummy interface).
#ifndef KIWI_CONTROLLER_TESTING_SCRIPTED_TRANSPORT_H
#define KIWI_CONTROLLER_TESTING_SCRIPTED_TRANSPORT_H

#include <array>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "kiwi_controller/can/transport.h"

namespace kiwi_controller {
namespace can {

class ScriptedTransport : public Transport {
 public:
  ScriptedTransport();
  ~ScriptedTransport() override;
  ScriptedTransport(const ScriptedTransport&) = delete;
  ScriptedTransport& operator=(const ScriptedTransport&) = delete;

  // The next send() must equal `expected` (framesEqual); it then makes `replies`
  // receivable, in order.
  void expectSend(const kiwi_can_frame_t& expected, std::vector<kiwi_can_frame_t> replies = {});
  // Makes `frame` receivable now, independent of the script.
  void injectReceive(const kiwi_can_frame_t& frame);

  // send(): kInvalidFrame for invalid frames, kError for a frame that does not
  // match the next expectation (or when none is left; recorded in failures()), else kOk.
  Status send(const kiwi_can_frame_t& frame) override;
  // receive(): returns queued frames immediately; when the queue is empty it
  // waits up to `timeout` for another thread's send()/injectReceive().
  Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override;
  int pollFd() const override { return event_fd_; }
  std::string describe() const override { return "scripted"; }

  std::size_t pendingExpectations() const;
  std::size_t pendingReceives() const;
  std::vector<std::string> failures() const;  // one line per mismatched / unexpected send
  // True when every expectation was met, nothing unexpected was sent and no reply is left unread.
  bool complete() const;

 private:
  struct Expectation {
    kiwi_can_frame_t expected;
    std::vector<kiwi_can_frame_t> replies;
  };
  void pushReceiveLocked(const kiwi_can_frame_t& frame);

  mutable std::mutex mutex_;
  std::condition_variable receivable_;
  std::deque<Expectation> expectations_;
  std::deque<kiwi_can_frame_t> receive_queue_;
  std::vector<std::string> failures_;
  int event_fd_;
};

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_TESTING_SCRIPTED_TRANSPORT_H

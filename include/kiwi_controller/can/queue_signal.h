// Internal helpers of the queue-backed transports (InProcessBus, the testing library's
// ScriptedTransport): an eventfd that polls readable while a queue is not empty, and a
// condition wait with the transports' timeout convention (negative = no limit).
#ifndef KIWI_CONTROLLER_CAN_QUEUE_SIGNAL_H
#define KIWI_CONTROLLER_CAN_QUEUE_SIGNAL_H

#include <sys/eventfd.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace kiwi_controller {
namespace can {
namespace detail {

// The eventfd mirrors "queue not empty" so pollFd() works like a socket's.
inline void signalReadable(int event_fd) {
  const uint64_t one = 1;
  ssize_t ignored = ::write(event_fd, &one, sizeof(one));
  (void)ignored;
}
inline void clearReadable(int event_fd) {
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
  // A zero timeout is a poll: wait_for would still enter the kernel (a futex wait that
  // times out at once), which was most of the lockstep simulator's time.
  if (timeout.count() == 0) return ready();
  return condition.wait_for(lock, timeout, ready);
}

}  // namespace detail
}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_QUEUE_SIGNAL_H

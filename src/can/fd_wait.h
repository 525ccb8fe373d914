// Internal: waiting for a readable descriptor with a microsecond deadline.
#ifndef KIWI_CONTROLLER_CAN_FD_WAIT_H
#define KIWI_CONTROLLER_CAN_FD_WAIT_H

#include <algorithm>
#include <chrono>

namespace kiwi_controller {
namespace can {
namespace detail {

enum class WaitResult { kReadable, kTimedOut, kError };

// A point in time receive() must return by; `unbounded` for negative timeouts.
struct Deadline {
  bool unbounded;
  std::chrono::steady_clock::time_point at;

  static Deadline after(std::chrono::microseconds timeout) {
    return Deadline{timeout.count() < 0, std::chrono::steady_clock::now() + std::max(timeout, std::chrono::microseconds(0))};
  }
};

// Waits until `fd` is readable or the deadline passes; retries on EINTR with the
// remaining time. A deadline already passed still polls once.
WaitResult waitReadable(int fd, const Deadline& deadline);

}  // namespace detail
}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_FD_WAIT_H

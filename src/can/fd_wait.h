// Internal: waiting for a readable descriptor with a microsecond deadline.
#ifndef KIWI_CONTROLLER_CAN_FD_WAIT_H
#define KIWI_CONTROLLER_CAN_FD_WAIT_H

#include <algorithm>
#include <chrono>

#include "kiwi_controller/can/transport.h"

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

// What a non-blocking receive() does after recv() failed with `recv_errno`: kOk = try the
// recv again (interrupted, or the socket became readable); kWouldBlock / kTimeout = nothing
// came in time; kError = the socket failed (*error_errno says why).
Status afterFailedRecv(int recv_errno, int fd, const Deadline& deadline, std::chrono::microseconds timeout,
                       int* error_errno);

}  // namespace detail
}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_FD_WAIT_H

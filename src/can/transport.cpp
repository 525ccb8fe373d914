#include "kiwi_controller/can/transport.h"

#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "fd_wait.h"
#include "kiwi_controller/can/socketcan_transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"

namespace kiwi_controller {
namespace can {

const char* toString(Status status) {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kTimeout: return "timeout";
    case Status::kWouldBlock: return "would block";
    case Status::kNoBufferSpace: return "no buffer space";
    case Status::kBusOff: return "bus off";
    case Status::kError: return "error";
    case Status::kInvalidFrame: return "invalid frame";
    case Status::kNotSupported: return "not supported (no CAN FD)";
  }
  return "unknown status";
}

Status validateFrame(const kiwi_can_frame_t& frame) {
  constexpr uint8_t kKnownFlags = KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR | KIWI_CAN_FLAG_ERROR;
  if (frame.dlc > KIWI_CAN_MAX_DLC) return Status::kInvalidFrame;
  if ((frame.flags & ~kKnownFlags) != 0) return Status::kInvalidFrame;
  // Linux error frames are their own kind (CAN_ERR_FLAG with class bits in the id);
  // EXT/RTR on them would not survive SocketCAN, so no transport accepts them.
  if ((frame.flags & KIWI_CAN_FLAG_ERROR) && (frame.flags & ~KIWI_CAN_FLAG_ERROR)) return Status::kInvalidFrame;
  const bool wide_id = (frame.flags & (KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_ERROR)) != 0;
  const uint32_t id_mask = wide_id ? KIWI_CAN_EFF_MASK : KIWI_CAN_SFF_MASK;
  if ((frame.id & ~id_mask) != 0) return Status::kInvalidFrame;
  return Status::kOk;
}

kiwi_can_frame_t makeFrame(uint32_t id, uint8_t flags, uint8_t dlc, const uint8_t* data) {
  kiwi_can_frame_t frame{};
  frame.id = id;
  frame.flags = flags;
  frame.dlc = dlc;
  if (data != nullptr) {
    std::memcpy(frame.data, data, std::min<std::size_t>(dlc, KIWI_CAN_MAX_DLC));
  }
  return frame;
}

bool framesEqual(const kiwi_can_frame_t& a, const kiwi_can_frame_t& b) {
  if (a.id != b.id || a.flags != b.flags || a.dlc != b.dlc) return false;
  const std::size_t length = std::min<std::size_t>(a.dlc, KIWI_CAN_MAX_DLC);
  return std::memcmp(a.data, b.data, length) == 0;
}

std::string formatFrame(const kiwi_can_frame_t& frame) {
  char buffer[96];
  int used = std::snprintf(buffer, sizeof(buffer), "0x%X%s%s%s [%u]", static_cast<unsigned>(frame.id),
                           (frame.flags & KIWI_CAN_FLAG_EXTENDED) ? " EXT" : "",
                           (frame.flags & KIWI_CAN_FLAG_RTR) ? " RTR" : "",
                           (frame.flags & KIWI_CAN_FLAG_ERROR) ? " ERR" : "", static_cast<unsigned>(frame.dlc));
  const std::size_t length = std::min<std::size_t>(frame.dlc, KIWI_CAN_MAX_DLC);
  for (std::size_t i = 0; i < length && used > 0 && static_cast<std::size_t>(used) < sizeof(buffer); ++i) {
    used += std::snprintf(buffer + used, sizeof(buffer) - used, " %02X", frame.data[i]);
  }
  return buffer;
}

Transport::~Transport() = default;

TransportStats Transport::stats() const { return snapshotCounters(); }

int Transport::sendBatch(const kiwi_can_frame_t* frames, int count, Status* statuses) {
  int sent = 0;
  for (int i = 0; i < count; ++i) {
    statuses[i] = send(frames[i]);
    if (statuses[i] == Status::kOk) ++sent;
  }
  return sent;
}

int Transport::receiveBatch(kiwi_can_frame_t* out, int capacity) {
  int count = 0;
  while (count < capacity && receive(out[count], std::chrono::microseconds(0)) == Status::kOk) ++count;
  return count;
}

Status Transport::sendFd(const CanFdFrame& frame) {
  kiwi_can_frame_t classic{};
  if (toClassicFrame(frame, &classic)) return send(classic);
  if (!isValidFdFrame(frame)) {
    bump(counters_.invalid_frames_rejected);
    return Status::kInvalidFrame;
  }
  // Without FD (SocketCAN: the interface's MTU) kNotSupported, whatever the override does.
  return carriesFd() ? sendFdFrame(frame) : Transport::sendFdFrame(frame);
}

Status Transport::sendFdFrame(const CanFdFrame&) {
  bump(counters_.send_errors);
  return Status::kNotSupported;
}

Status Transport::receiveFd(CanFdFrame& out, std::chrono::microseconds timeout) {
  kiwi_can_frame_t classic{};
  const Status status = receive(classic, timeout);
  if (status == Status::kOk) out = toFdFrame(classic);
  return status;
}

Status SharedReceiveTransport::receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) {
  CanFdFrame frame;
  const Status status = receiveAny(frame, timeout, false);
  if (status == Status::kOk) toClassicFrame(frame, &out);
  return status;
}

Status SharedReceiveTransport::receiveFd(CanFdFrame& out, std::chrono::microseconds timeout) {
  return receiveAny(out, timeout, true);
}

std::string Transport::fdUnavailableReason() const {
  return carriesFd() ? std::string() : describe() + ": does not carry CAN FD frames (classical CAN only)";
}

Status Transport::countReceiveErrno(int errno_value) {
  bump(counters_.receive_errors);
  counters_.last_errno.store(errno_value, std::memory_order_relaxed);
  return Status::kError;
}

Status Transport::countSendErrno(int errno_value) {
  bump(counters_.send_errors);
  if (errno_value == ENOBUFS) {
    bump(counters_.send_no_buffer);
    return counters_.bus_off.load(std::memory_order_relaxed) ? Status::kBusOff : Status::kNoBufferSpace;
  }
  if (errno_value == EAGAIN || errno_value == EWOULDBLOCK) {
    bump(counters_.send_would_block);
    return Status::kWouldBlock;
  }
  counters_.last_errno.store(errno_value, std::memory_order_relaxed);
  return counters_.bus_off.load(std::memory_order_relaxed) ? Status::kBusOff : Status::kError;
}

TransportStats Transport::snapshotCounters() const {
  TransportStats out;
#define KIWI_CAN_SNAPSHOT(name) out.name = counters_.name.load(std::memory_order_relaxed);
  KIWI_CAN_TRANSPORT_COUNTERS(KIWI_CAN_SNAPSHOT)
#undef KIWI_CAN_SNAPSHOT
  out.bus_off = counters_.bus_off.load(std::memory_order_relaxed);
  out.last_errno = counters_.last_errno.load(std::memory_order_relaxed);
  return out;
}

std::unique_ptr<Transport> openTransport(const std::string& can_interface, std::string* error, bool require_fd) {
  std::string local_error;
  std::string* error_out = error != nullptr ? error : &local_error;
  if (can_interface.rfind("udp://", 0) == 0) {
    return UdpBusTransport::open(can_interface, error_out);  // carries FD frames always
  }
  if (can_interface.find("://") != std::string::npos) {
    *error_out = "can_interface '" + can_interface + "': unknown scheme (expected udp://239.X.Y.Z:PORT or a CAN interface name)";
    return nullptr;
  }
  return SocketCanTransport::open(can_interface, error_out, require_fd);
}

namespace detail {

Status afterFailedRecv(int recv_errno, int fd, const Deadline& deadline, std::chrono::microseconds timeout,
                       int* error_errno) {
  if (recv_errno == EINTR) return Status::kOk;
  if (recv_errno != EAGAIN && recv_errno != EWOULDBLOCK) {
    *error_errno = recv_errno;
    return Status::kError;
  }
  const WaitResult waited = waitReadable(fd, deadline);
  if (waited == WaitResult::kReadable) return Status::kOk;
  if (waited == WaitResult::kError) {
    *error_errno = errno;
    return Status::kError;
  }
  return timeout.count() == 0 ? Status::kWouldBlock : Status::kTimeout;
}

WaitResult waitReadable(int fd, const Deadline& deadline) {
  pollfd descriptor{fd, POLLIN, 0};
  for (;;) {
    timespec remaining_ts{};
    timespec* timeout_ts = nullptr;
    if (!deadline.unbounded) {
      auto remaining = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline.at - std::chrono::steady_clock::now());
      if (remaining.count() < 0) remaining = std::chrono::nanoseconds(0);
      remaining_ts.tv_sec = static_cast<time_t>(remaining.count() / 1000000000);
      remaining_ts.tv_nsec = static_cast<long>(remaining.count() % 1000000000);
      timeout_ts = &remaining_ts;
    }
    const int ready = ::ppoll(&descriptor, 1, timeout_ts, nullptr);
    if (ready > 0) return WaitResult::kReadable;
    if (ready == 0) return WaitResult::kTimedOut;
    if (errno != EINTR) return WaitResult::kError;
  }
}

}  // namespace detail
}  // namespace can
}  // namespace kiwi_controller

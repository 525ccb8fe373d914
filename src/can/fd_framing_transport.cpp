#include "kiwi_controller/can/fd_framing_transport.h"

#include "fd_wait.h"

#include <algorithm>

namespace kiwi_controller {
namespace can {

std::unique_ptr<FdFramingTransport> FdFramingTransport::wrap(std::unique_ptr<Transport> inner, std::string* error) {
  std::string local_error;
  std::string* error_out = error != nullptr ? error : &local_error;
  if (!inner) {
    *error_out = "FD framing: no transport to wrap";
    return nullptr;
  }
  if (!inner->carriesFd()) {
    *error_out = inner->fdUnavailableReason();
    return nullptr;
  }
  return std::unique_ptr<FdFramingTransport>(new FdFramingTransport(std::move(inner)));
}

Status FdFramingTransport::send(const kiwi_can_frame_t& frame) {
  if (validateFrame(frame) != Status::kOk) {
    bump(counters_.invalid_frames_rejected);
    return Status::kInvalidFrame;
  }
  if (frame.flags & KIWI_CAN_FLAG_ERROR) return inner_->send(frame);
  if (frame.flags & KIWI_CAN_FLAG_RTR) {  // FD has no remote frames
    bump(counters_.send_errors);
    remote_frames_skipped_.fetch_add(1, std::memory_order_relaxed);
    return Status::kNotSupported;
  }
  CanFdFrame fd = toFdFrame(frame);
  fd.flags = static_cast<uint8_t>((frame.flags & KIWI_CAN_FLAG_EXTENDED) | kFdFlagFd | kFdFlagBrs);
  const Status status = inner_->sendFd(fd);
  if (status == Status::kOk) fd_frames_sent_.fetch_add(1, std::memory_order_relaxed);
  return status;
}

Status FdFramingTransport::receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) {
  const detail::Deadline deadline = detail::Deadline::after(timeout);
  std::chrono::microseconds wait = timeout;
  for (;;) {
    CanFdFrame fd;
    const Status status = inner_->receiveFd(fd, wait);
    if (status != Status::kOk) return status;
    if (!(fd.flags & kFdFlagFd)) {
      toClassicFrame(fd, &out);
      classical_frames_received_.fetch_add(1, std::memory_order_relaxed);
      return Status::kOk;
    }
    if (fd.length <= KIWI_CAN_MAX_DLC) {
      fd.flags = static_cast<uint8_t>(fd.flags & KIWI_CAN_FLAG_EXTENDED);  // BRS, ESI dropped
      toClassicFrame(fd, &out);
      fd_frames_received_.fetch_add(1, std::memory_order_relaxed);
      return Status::kOk;
    }
    fd_frames_too_long_.fetch_add(1, std::memory_order_relaxed);
    if (!deadline.unbounded) {
      const auto left = std::chrono::duration_cast<std::chrono::microseconds>(deadline.at - std::chrono::steady_clock::now());
      wait = std::max(left, std::chrono::microseconds(0));
    }
  }
}

std::string FdFramingTransport::describe() const { return inner_->describe() + ", classical frames as CAN FD (BRS)"; }

TransportStats FdFramingTransport::stats() const {
  TransportStats out = inner_->stats();
  const TransportStats own = snapshotCounters();
  out.invalid_frames_rejected += own.invalid_frames_rejected;
  out.send_errors += own.send_errors;
  out.fd_frames_skipped += fd_frames_too_long_.load(std::memory_order_relaxed);
  return out;
}

FdFramingStats FdFramingTransport::fdFramingStats() const {
  FdFramingStats out;
  out.fd_frames_sent = fd_frames_sent_.load(std::memory_order_relaxed);
  out.fd_frames_received = fd_frames_received_.load(std::memory_order_relaxed);
  out.classical_frames_received = classical_frames_received_.load(std::memory_order_relaxed);
  out.fd_frames_too_long = fd_frames_too_long_.load(std::memory_order_relaxed);
  out.remote_frames_skipped = remote_frames_skipped_.load(std::memory_order_relaxed);
  return out;
}

std::unique_ptr<Transport> openFramedTransport(const std::string& can_interface, bool fd_framing, std::string* error) {
  std::unique_ptr<Transport> transport = openTransport(can_interface, error, fd_framing);
  if (!transport || !fd_framing) return transport;
  return FdFramingTransport::wrap(std::move(transport), error);
}

}  // namespace can
}  // namespace kiwi_controller

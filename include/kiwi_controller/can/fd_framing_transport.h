// FdFramingTransport: classical CANopen traffic carried as CAN FD frames. A decorator over a
// transport that carries FD (carriesFd()): its user keeps sending and receiving classical
// kiwi_can_frame_t, the wire sees CAN FD frames with bit-rate switch, as a CANopen network
// on CAN FD carries its classical-sized PDOs (docs/can_transport.md, "FD framing").
//
//   send(data frame)  -> sendFd() of the same id (and EXTENDED), data and length (<= 8),
//                        kFdFlagFd | kFdFlagBrs
//   send(remote frame)-> not sent: CAN FD has no remote frames; counted
//                        (remote_frames_skipped) and kNotSupported
//   send(error frame) -> the inner send(), unchanged (a controller report, not a frame to frame)
//   receive()         -> an FD frame of <= 8 bytes as the classical frame (FD flags dropped);
//                        a classical frame as it is (a classical node on the bus; counted,
//                        classical_frames_received); an FD frame of > 8 bytes is skipped and
//                        counted (fd_frames_too_long, and stats().fd_frames_skipped)
//   sendFd()/receiveFd() pass through to the inner transport.
// Allocation-free per frame when the inner transport's path is; receive() reads the clock
// only when it skips a frame under a positive timeout.
#ifndef KIWI_CONTROLLER_CAN_FD_FRAMING_TRANSPORT_H
#define KIWI_CONTROLLER_CAN_FD_FRAMING_TRANSPORT_H

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "kiwi_controller/can/transport.h"

namespace kiwi_controller {
namespace can {

// What only the decorator counts (the inner transport's counters are in stats()).
struct FdFramingStats {
  uint64_t fd_frames_sent = 0;             // classical data frames sent as FD frames
  uint64_t fd_frames_received = 0;         // FD frames of <= 8 bytes handed out as classical
  uint64_t classical_frames_received = 0;  // classical frames handed out as they came
  uint64_t fd_frames_too_long = 0;         // FD frames of > 8 bytes skipped by receive()
  uint64_t remote_frames_skipped = 0;      // remote frames send() refused (kNotSupported)
};

class FdFramingTransport : public Transport {
 public:
  // Wraps `inner`; nullptr and *error = inner's fdUnavailableReason() when it does not carry
  // FD (or "no transport" when inner is null).
  static std::unique_ptr<FdFramingTransport> wrap(std::unique_ptr<Transport> inner, std::string* error);

  Status send(const kiwi_can_frame_t& frame) override;
  Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override;
  Status sendFd(const CanFdFrame& frame) override { return inner_->sendFd(frame); }
  Status receiveFd(CanFdFrame& out, std::chrono::microseconds timeout) override {
    return inner_->receiveFd(out, timeout);
  }
  bool carriesFd() const override { return true; }
  int pollFd() const override { return inner_->pollFd(); }
  // "<inner>, classical frames as CAN FD (BRS)"
  std::string describe() const override;
  // The inner transport's counters; the decorator's refusals (invalid frames, remote frames)
  // added to invalid_frames_rejected / send_errors, its too-long FD frames to fd_frames_skipped.
  TransportStats stats() const override;

  FdFramingStats fdFramingStats() const;
  Transport& inner() { return *inner_; }
  const Transport& inner() const { return *inner_; }

 private:
  explicit FdFramingTransport(std::unique_ptr<Transport> inner) : inner_(std::move(inner)) {}

  std::unique_ptr<Transport> inner_;
  std::atomic<uint64_t> fd_frames_sent_{0};
  std::atomic<uint64_t> fd_frames_received_{0};
  std::atomic<uint64_t> classical_frames_received_{0};
  std::atomic<uint64_t> fd_frames_too_long_{0};
  std::atomic<uint64_t> remote_frames_skipped_{0};
};

// openTransport(can_interface, error, fd_framing) and, with fd_framing, the decorator over it:
// an interface that cannot carry FD is refused with its one-line reason.
std::unique_ptr<Transport> openFramedTransport(const std::string& can_interface, bool fd_framing, std::string* error);

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_FD_FRAMING_TRANSPORT_H

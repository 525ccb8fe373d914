// Raw SocketCAN (AF_CAN / CAN_RAW) transport for can0, vcan0, ...
#ifndef KIWI_CONTROLLER_CAN_SOCKETCAN_TRANSPORT_H
#define KIWI_CONTROLLER_CAN_SOCKETCAN_TRANSPORT_H

#include <memory>
#include <cstddef>
#include <string>

#include "kiwi_controller/can/transport.h"

namespace kiwi_controller {
namespace can {

class SocketCanTransport : public SharedReceiveTransport {
 public:
  // Opens a raw socket bound to `interface_name` with all error classes enabled
  // (CAN_RAW_ERR_FILTER = CAN_ERR_MASK) and own frames not looped back (the
  // CAN_RAW_RECV_OWN_MSGS default). nullptr and a one-line *error on failure.
  // An interface whose MTU is CANFD_MTU (72) gets CAN_RAW_FD_FRAMES and carries FD frames;
  // with require_fd one that cannot (MTU 16, classical CAN) is refused with one line naming it.
  static std::unique_ptr<SocketCanTransport> open(const std::string& interface_name, std::string* error,
                                                  bool require_fd = false);
  ~SocketCanTransport() override;

  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  Status send(const kiwi_can_frame_t& frame) override;
  // One sendmmsg per batch (up to 32 frames): a control cycle's frames in one system call.
  int sendBatch(const kiwi_can_frame_t* frames, int count, Status* statuses) override;
  // sendFd(): kNotSupported on an interface without FD.
  bool carriesFd() const override { return fd_frames_; }
  std::string fdUnavailableReason() const override;
  int mtu() const { return mtu_; }
  int pollFd() const override { return socket_fd_; }
  std::string describe() const override;

  // The error classes the socket asked the kernel for (getsockopt readback).
  uint32_t errorFilterMask() const;

 private:
  SocketCanTransport(int socket_fd, std::string interface_name, int mtu, bool fd_frames);
  Status receiveAny(CanFdFrame& out, std::chrono::microseconds timeout, bool accept_fd) override;
  // FD frames as canfd_frame (CANFD_MTU writes).
  Status sendFdFrame(const CanFdFrame& frame) override;
  Status writeWhole(const void* linux_frame, std::size_t size);

  int socket_fd_;
  std::string interface_name_;
  int mtu_;
  bool fd_frames_;
};

// "can_interface 'vcan0': no CAN FD (MTU 16, ...)": why an interface of this MTU carries no FD.
std::string socketCanNoFdReason(const std::string& interface_name, int mtu);

// True if this kernel can open an AF_CAN raw socket; *reason gets strerror otherwise.
bool socketCanAvailable(std::string* reason);

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_SOCKETCAN_TRANSPORT_H

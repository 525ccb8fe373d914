// Raw SocketCAN (AF_CAN / CAN_RAW) transport for can0, vcan0, ...
#ifndef KIWI_CONTROLLER_CAN_SOCKETCAN_TRANSPORT_H
#define KIWI_CONTROLLER_CAN_SOCKETCAN_TRANSPORT_H

#include <memory>
#include <string>

#include "kiwi_controller/can/transport.h"

namespace kiwi_controller {
namespace can {

class SocketCanTransport : public Transport {
 public:
  // Opens a raw socket bound to `interface_name` with all error classes enabled
  // (CAN_RAW_ERR_FILTER = CAN_ERR_MASK) and own frames not looped back (the
  // CAN_RAW_RECV_OWN_MSGS default). nullptr and a one-line *error on failure.
  static std::unique_ptr<SocketCanTransport> open(const std::string& interface_name, std::string* error);
  ~SocketCanTransport() override;

  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  Status send(const kiwi_can_frame_t& frame) override;
  Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override;
  int pollFd() const override { return socket_fd_; }
  std::string describe() const override;

  // The error classes the socket asked the kernel for (getsockopt readback).
  uint32_t errorFilterMask() const;

 private:
  SocketCanTransport(int socket_fd, std::string interface_name);

  int socket_fd_;
  std::string interface_name_;
};

// True if this kernel can open an AF_CAN raw socket; *reason gets strerror otherwise.
bool socketCanAvailable(std::string* reason);

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_SOCKETCAN_TRANSPORT_H

#include "kiwi_controller/can/socketcan_transport.h"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if_arp.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "batch_send.h"
#include "fd_wait.h"

namespace kiwi_controller {
namespace can {

namespace {

std::string interfaceError(const std::string& name, const std::string& reason) {
  return "can_interface '" + name + "': " + reason;
}

canid_t toLinuxId(const CanFdFrame& frame) {
  if (frame.flags & KIWI_CAN_FLAG_ERROR) return CAN_ERR_FLAG | (frame.id & CAN_ERR_MASK);
  canid_t id = frame.id;
  if (frame.flags & KIWI_CAN_FLAG_EXTENDED) id |= CAN_EFF_FLAG;
  if (frame.flags & KIWI_CAN_FLAG_RTR) id |= CAN_RTR_FLAG;
  return id;
}

// A valid classical frame as Linux's struct can_frame (RTR frames carry no data bytes).
can_frame toLinuxFrame(const kiwi_can_frame_t& frame) {
  can_frame linux_frame{};
  linux_frame.can_id = toLinuxId(toFdFrame(frame));
  linux_frame.len = frame.dlc;
  if ((frame.flags & KIWI_CAN_FLAG_RTR) == 0) std::memcpy(linux_frame.data, frame.data, frame.dlc);
  return linux_frame;
}

}  // namespace

std::string socketCanNoFdReason(const std::string& interface_name, int mtu) {
  return interfaceError(interface_name, "no CAN FD (MTU " + std::to_string(mtu) + ", classical CAN only; FD needs MTU " +
                                            std::to_string(CANFD_MTU) + ": ip link set " + interface_name + " mtu " +
                                            std::to_string(CANFD_MTU) + ")");
}

bool socketCanAvailable(std::string* reason) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    if (reason != nullptr) *reason = std::strerror(errno);
    return false;
  }
  ::close(fd);
  return true;
}

std::unique_ptr<SocketCanTransport> SocketCanTransport::open(const std::string& interface_name, std::string* error,
                                                             bool require_fd) {
  if (interface_name.empty() || interface_name.size() >= IFNAMSIZ ||
      interface_name.find_first_of("/: \t") != std::string::npos) {
    *error = interfaceError(interface_name, "not a valid interface name (expected e.g. can0, vcan0, or udp://239.X.Y.Z:PORT)");
    return nullptr;
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int saved_errno = errno;
    if (saved_errno == EAFNOSUPPORT || saved_errno == EPROTONOSUPPORT) {
      *error = std::string("SocketCAN not available in this kernel (AF_CAN: ") + std::strerror(saved_errno) +
               "); use a udp:// bus URL or run in a VM with vcan";
    } else {
      *error = interfaceError(interface_name, std::string("cannot open CAN_RAW socket (") + std::strerror(saved_errno) + ")");
    }
    return nullptr;
  }
  auto fail = [&](const std::string& reason) -> std::unique_ptr<SocketCanTransport> {
    ::close(fd);
    *error = interfaceError(interface_name, reason);
    return nullptr;
  };

  ifreq request{};
  std::memcpy(request.ifr_name, interface_name.c_str(), interface_name.size() + 1);
  if (::ioctl(fd, SIOCGIFINDEX, &request) != 0) {
    return fail(std::string("no such CAN interface (") + std::strerror(errno) + ")");
  }
  const int if_index = request.ifr_ifindex;
  if (::ioctl(fd, SIOCGIFHWADDR, &request) != 0) {
    return fail(std::string("cannot read link type (") + std::strerror(errno) + ")");
  }
  if (request.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    return fail("not a CAN interface (link type " + std::to_string(request.ifr_hwaddr.sa_family) + ", CAN is " +
                std::to_string(ARPHRD_CAN) + ")");
  }
  if (::ioctl(fd, SIOCGIFMTU, &request) != 0) {
    return fail(std::string("cannot read the MTU (") + std::strerror(errno) + ")");
  }
  const int mtu = request.ifr_mtu;
  bool fd_frames = false;
  if (mtu == static_cast<int>(CANFD_MTU)) {
    const int on = 1;
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) != 0) {
      return fail(std::string("CAN_RAW_FD_FRAMES (") + std::strerror(errno) + ")");
    }
    fd_frames = true;
  } else if (require_fd) {
    ::close(fd);
    *error = socketCanNoFdReason(interface_name, mtu);
    return nullptr;
  }
  // Every error class: bus-off, controller state, ACK, protocol errors... arrive
  // as frames with KIWI_CAN_FLAG_ERROR, and bus-off is also tracked in stats.
  const can_err_mask_t error_mask = CAN_ERR_MASK;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &error_mask, sizeof(error_mask)) != 0) {
    return fail(std::string("CAN_RAW_ERR_FILTER (") + std::strerror(errno) + ")");
  }
  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = if_index;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    return fail(std::string("bind (") + std::strerror(errno) + ")");
  }
  return std::unique_ptr<SocketCanTransport>(new SocketCanTransport(fd, interface_name, mtu, fd_frames));
}

SocketCanTransport::SocketCanTransport(int socket_fd, std::string interface_name, int mtu, bool fd_frames)
    : socket_fd_(socket_fd), interface_name_(std::move(interface_name)), mtu_(mtu), fd_frames_(fd_frames) {}

std::string SocketCanTransport::fdUnavailableReason() const {
  return fd_frames_ ? std::string() : socketCanNoFdReason(interface_name_, mtu_);
}

SocketCanTransport::~SocketCanTransport() { ::close(socket_fd_); }

// One frame (can_frame or canfd_frame) written whole; retried on EINTR.
Status SocketCanTransport::writeWhole(const void* linux_frame, std::size_t size) {
  for (;;) {
    const ssize_t written = ::write(socket_fd_, linux_frame, size);
    if (written == static_cast<ssize_t>(size)) {
      bump(counters_.frames_sent);
      return Status::kOk;
    }
    if (written < 0 && errno == EINTR) continue;
    return countSendErrno(written < 0 ? errno : EIO);
  }
}

Status SocketCanTransport::send(const kiwi_can_frame_t& frame) {
  if (validateFrame(frame) != Status::kOk) {
    bump(counters_.invalid_frames_rejected);
    return Status::kInvalidFrame;
  }
  const can_frame linux_frame = toLinuxFrame(frame);
  return writeWhole(&linux_frame, sizeof(linux_frame));
}

int SocketCanTransport::sendBatch(const kiwi_can_frame_t* frames, int count, Status* statuses) {
  return detail::sendFrameBatches<sizeof(can_frame)>(
      socket_fd_, nullptr, 0, frames, count, statuses,
      [this](const kiwi_can_frame_t& frame, uint8_t (&bytes)[sizeof(can_frame)]) -> std::size_t {
        if (validateFrame(frame) != Status::kOk) {
          bump(counters_.invalid_frames_rejected);
          return 0;
        }
        const can_frame linux_frame = toLinuxFrame(frame);
        std::memcpy(bytes, &linux_frame, sizeof(linux_frame));
        return sizeof(linux_frame);
      },
      [this](int errno_value) { return sentOrError(errno_value); });
}

Status SocketCanTransport::sendFdFrame(const CanFdFrame& frame) {
  canfd_frame linux_frame{};
  linux_frame.can_id = toLinuxId(frame);
  linux_frame.len = frame.length;
  linux_frame.flags = ((frame.flags & kFdFlagBrs) ? CANFD_BRS : 0) | ((frame.flags & kFdFlagEsi) ? CANFD_ESI : 0);
#ifdef CANFD_FDF
  linux_frame.flags |= CANFD_FDF;
#endif
  std::memcpy(linux_frame.data, frame.data, frame.length);
  return writeWhole(&linux_frame, sizeof(linux_frame));
}

Status SocketCanTransport::receiveAny(CanFdFrame& out, std::chrono::microseconds timeout, bool accept_fd) {
  const detail::Deadline deadline = detail::Deadline::after(timeout);
  for (;;) {
    // A socket with CAN_RAW_FD_FRAMES reads CAN_MTU bytes for a classical frame and
    // CANFD_MTU for an FD one; a classical socket only ever reads CAN_MTU.
    canfd_frame linux_frame{};
    const ssize_t got = ::recv(socket_fd_, &linux_frame, sizeof(linux_frame), MSG_DONTWAIT);
    if (got < 0) {
      int error_errno = 0;
      const Status status = detail::afterFailedRecv(errno, socket_fd_, deadline, timeout, &error_errno);
      if (status == Status::kOk) continue;
      return status == Status::kError ? countReceiveErrno(error_errno) : status;
    }
    const bool fd = got == static_cast<ssize_t>(CANFD_MTU);
    if ((got != static_cast<ssize_t>(CAN_MTU) && !fd) || linux_frame.len > (fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN) ||
        (fd && (!isValidFdLength(linux_frame.len) || (linux_frame.can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG))))) {
      bump(counters_.malformed_dropped);
      continue;
    }
    CanFdFrame frame;
    frame.length = linux_frame.len;
    if (linux_frame.can_id & CAN_ERR_FLAG) {
      frame.flags = KIWI_CAN_FLAG_ERROR;
      frame.id = linux_frame.can_id & CAN_ERR_MASK;
      bump(counters_.error_frames_received);
      if (frame.id & CAN_ERR_BUSOFF) {
        bump(counters_.bus_off_events);
        counters_.bus_off.store(true, std::memory_order_relaxed);
      }
      if (frame.id & CAN_ERR_RESTARTED) counters_.bus_off.store(false, std::memory_order_relaxed);
    } else if (linux_frame.can_id & CAN_EFF_FLAG) {
      frame.flags = KIWI_CAN_FLAG_EXTENDED;
      frame.id = linux_frame.can_id & CAN_EFF_MASK;
    } else {
      frame.id = linux_frame.can_id & CAN_SFF_MASK;
    }
    if (fd) {
      frame.flags |= kFdFlagFd | ((linux_frame.flags & CANFD_BRS) ? kFdFlagBrs : 0) |
                     ((linux_frame.flags & CANFD_ESI) ? kFdFlagEsi : 0);
      std::memcpy(frame.data, linux_frame.data, frame.length);
      if (!accept_fd) {
        bump(counters_.fd_frames_skipped);
        continue;
      }
    } else if (linux_frame.can_id & CAN_RTR_FLAG && !(linux_frame.can_id & CAN_ERR_FLAG)) {
      frame.flags |= KIWI_CAN_FLAG_RTR;
    } else {
      std::memcpy(frame.data, linux_frame.data, frame.length);
    }
    bump(counters_.frames_received);
    out = frame;
    return Status::kOk;
  }
}

std::string SocketCanTransport::describe() const { return "socketcan:" + interface_name_; }

uint32_t SocketCanTransport::errorFilterMask() const {
  can_err_mask_t mask = 0;
  socklen_t length = sizeof(mask);
  if (::getsockopt(socket_fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, &length) != 0) return 0;
  return mask;
}

}  // namespace can
}  // namespace kiwi_controller

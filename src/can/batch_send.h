// Internal: a batch of frames sent with sendmmsg, each frame's outcome reported as its own
// send() would report it (UdpBusTransport, SocketCanTransport).
#ifndef KIWI_CONTROLLER_CAN_BATCH_SEND_H
#define KIWI_CONTROLLER_CAN_BATCH_SEND_H

#include <sys/socket.h>
#include <sys/uio.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>

#include "kiwi_controller/can/transport.h"

namespace kiwi_controller {
namespace can {
namespace detail {

// frames[0..count) in order, up to 32 per sendmmsg to `name` (null on a bound socket).
// encode(frame, bytes) writes the frame as the socket carries it (at most kFrameBytes) and
// returns its size, or 0 for a frame it refused (that frame's status is kInvalidFrame; the
// caller counted it). outcome(errno_value) counts a frame that went out (0) or failed and
// returns its status. When the kernel refuses a frame, that one fails and the rest are tried
// again, as frame-by-frame sends would. Returns how many went out.
template <std::size_t kFrameBytes, typename Encode, typename Outcome>
int sendFrameBatches(int fd, void* name, socklen_t name_len, const kiwi_can_frame_t* frames, int count,
                     Status* statuses, Encode&& encode, Outcome&& outcome) {
  constexpr int kBatch = 32;
  alignas(8) std::uint8_t bytes[kBatch][kFrameBytes];
  iovec iov[kBatch];
  mmsghdr messages[kBatch];
  int index_of[kBatch];
  int sent_total = 0;
  for (int next = 0; next < count;) {
    int n = 0;
    for (; next < count && n < kBatch; ++next) {
      const std::size_t size = encode(frames[next], bytes[n]);
      if (size == 0) {
        statuses[next] = Status::kInvalidFrame;
        continue;
      }
      iov[n] = iovec{bytes[n], size};
      messages[n] = mmsghdr{};
      messages[n].msg_hdr.msg_name = name;
      messages[n].msg_hdr.msg_namelen = name_len;
      messages[n].msg_hdr.msg_iov = &iov[n];
      messages[n].msg_hdr.msg_iovlen = 1;
      index_of[n++] = next;
    }
    for (int first = 0; first < n;) {
      const int sent = ::sendmmsg(fd, messages + first, static_cast<unsigned>(n - first), MSG_DONTWAIT | MSG_NOSIGNAL);
      if (sent < 0 && errno == EINTR) continue;
      if (sent <= 0) {
        statuses[index_of[first++]] = outcome(sent < 0 ? errno : EIO);
        continue;
      }
      for (int k = first; k < first + sent; ++k) {
        const bool whole = messages[k].msg_len == iov[k].iov_len;
        statuses[index_of[k]] = outcome(whole ? 0 : EMSGSIZE);
        if (whole) ++sent_total;
      }
      first += sent;
    }
  }
  return sent_total;
}

}  // namespace detail
}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_BATCH_SEND_H

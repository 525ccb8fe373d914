// Internal: a batch of frames in one sendmmsg, each message's outcome reported as its own
// send() would report it (UdpBusTransport, SocketCanTransport).
#ifndef KIWI_CONTROLLER_CAN_BATCH_SEND_H
#define KIWI_CONTROLLER_CAN_BATCH_SEND_H

#include <sys/socket.h>

#include <cerrno>

namespace kiwi_controller {
namespace can {
namespace detail {

// Sends messages[0..count) in order, retrying after EINTR. When the kernel refuses one, that
// message fails with its errno and the rest are tried again (as frame-by-frame sends would).
// done(k, sent_bytes, errno_value): per message; errno_value 0 when it went out.
template <typename Done>
void sendEachMessage(int fd, mmsghdr* messages, int count, Done&& done) {
  for (int first = 0; first < count;) {
    const int sent = ::sendmmsg(fd, messages + first, static_cast<unsigned>(count - first), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (sent < 0 && errno == EINTR) continue;
    if (sent <= 0) {
      done(first, 0u, sent < 0 ? errno : EIO);
      ++first;
      continue;
    }
    for (int k = first; k < first + sent; ++k) done(k, messages[k].msg_len, 0);
    first += sent;
  }
}

}  // namespace detail
}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_BATCH_SEND_H

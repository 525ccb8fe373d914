#include "kiwi_controller/can/udp_bus_transport.h"

#include <arpa/inet.h>
#include <linux/filter.h>
#include <netinet/in.h>
#include <sys/epoll.h>
#include <sys/random.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "batch_send.h"
#include "fd_wait.h"

namespace kiwi_controller {
namespace can {

namespace {

std::string urlError(const std::string& url, const std::string& reason) {
  return "can_interface '" + url + "': " + reason;
}

void putLe32(uint8_t* out, uint32_t value) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<uint8_t>(value >> (8 * i));
}
void putLe64(uint8_t* out, uint64_t value) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(value >> (8 * i));
}
uint32_t getLe32(const uint8_t* in) {
  uint32_t value = 0;
  for (int i = 3; i >= 0; --i) value = (value << 8) | in[i];
  return value;
}
uint64_t getLe64(const uint8_t* in) {
  uint64_t value = 0;
  for (int i = 7; i >= 0; --i) value = (value << 8) | in[i];
  return value;
}

bool randomSenderId(uint64_t* out) {
  // getrandom, not the clock/pid: two endpoints in one process must never collide.
  for (;;) {
    uint64_t value = 0;
    const ssize_t got = ::getrandom(&value, sizeof(value), 0);
    if (got == static_cast<ssize_t>(sizeof(value))) {
      if (value == 0) continue;  // 0 marks an unused peer slot
      *out = value;
      return true;
    }
    if (got < 0 && errno != EINTR) return false;
  }
}

std::string errnoText(int errno_value) { return std::strerror(errno_value); }

int64_t monotonicNs() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
}

int64_t realtimeNs() {
  timespec now{};
  ::clock_gettime(CLOCK_REALTIME, &now);
  return static_cast<int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
}

// "bitrate=N&dbitrate=D" after the '?': each once, digits in range; dbitrate needs bitrate.
bool parseUdpBusOptions(const std::string& url, const std::string& options, UdpBusAddress* address,
                        std::string* error) {
  const std::string range = std::to_string(kUdpBusMinBitrateBps) + ".." + std::to_string(kUdpBusMaxBitrateBps);
  const std::string data_range = "bitrate.." + std::to_string(kUdpBusMaxDataBitrateBps);
  bool have_bitrate = false, have_data_bitrate = false;
  unsigned long data_bitrate = 0;
  std::string data_text;
  std::size_t begin = 0;
  for (;;) {
    const std::size_t end = options.find('&', begin);
    const std::string option = options.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    const std::size_t equals = option.find('=');
    const std::string key = option.substr(0, equals);
    if ((key != "bitrate" && key != "dbitrate") || equals == std::string::npos) {
      *error = urlError(url, "unknown option '" + option + "' (expected ?bitrate=N with N in " + range + " bit/s)");
      return false;
    }
    const bool data = key == "dbitrate";
    if (data ? have_data_bitrate : have_bitrate) {
      *error = urlError(url, key + " given twice");
      return false;
    }
    const std::string value = option.substr(equals + 1);
    unsigned long bitrate = 0;
    const bool digits = !value.empty() && value.size() <= 7 && value.find_first_not_of("0123456789") == std::string::npos;
    if (digits) bitrate = std::stoul(value);
    if (data) {
      if (!digits || bitrate > kUdpBusMaxDataBitrateBps) {
        *error = urlError(url, "dbitrate '" + value + "' is not a whole number of bit/s in " + data_range);
        return false;
      }
      data_bitrate = bitrate;
      data_text = value;
      have_data_bitrate = true;
    } else {
      if (!digits || bitrate < kUdpBusMinBitrateBps || bitrate > kUdpBusMaxBitrateBps) {
        *error = urlError(url, "bitrate '" + value + "' is not a whole number of bit/s in " + range);
        return false;
      }
      address->bitrate_bps = static_cast<uint32_t>(bitrate);
      have_bitrate = true;
    }
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  if (have_data_bitrate) {
    if (!have_bitrate) {
      *error = urlError(url, "dbitrate needs a bitrate (?bitrate=N&dbitrate=D)");
      return false;
    }
    if (data_bitrate < address->bitrate_bps) {
      *error = urlError(url, "dbitrate '" + data_text + "' is below the bitrate " + std::to_string(address->bitrate_bps) +
                                 " (expected D in " + data_range + ")");
      return false;
    }
    address->data_bitrate_bps = static_cast<uint32_t>(data_bitrate);
  }
  return true;
}

}  // namespace

bool parseUdpBusUrl(const std::string& url, UdpBusAddress* address, std::string* error) {
  const std::string scheme = "udp://";
  if (url.rfind(scheme, 0) != 0) {
    *error = urlError(url, "expected udp://239.X.Y.Z:PORT");
    return false;
  }
  std::string rest = url.substr(scheme.size());
  std::string options;
  const std::size_t question = rest.find('?');
  if (question != std::string::npos) {
    options = rest.substr(question + 1);
    rest = rest.substr(0, question);
  }
  const std::size_t colon = rest.rfind(':');
  if (colon == std::string::npos) {
    *error = urlError(url, "missing :PORT (expected udp://239.X.Y.Z:PORT)");
    return false;
  }
  const std::string host = rest.substr(0, colon);
  const std::string port_text = rest.substr(colon + 1);
  in_addr group{};
  if (host.empty() || ::inet_pton(AF_INET, host.c_str(), &group) != 1) {
    *error = urlError(url, "'" + host + "' is not a dotted IPv4 address");
    return false;
  }
  const uint32_t group_host_order = ntohl(group.s_addr);
  if ((group_host_order >> 24) != 239) {
    *error = urlError(url, "not a multicast group in 239.0.0.0/8");
    return false;
  }
  if (port_text.empty() || port_text.size() > 5 || port_text.find_first_not_of("0123456789") != std::string::npos) {
    *error = urlError(url, "port '" + port_text + "' is not a number in 1..65535");
    return false;
  }
  const unsigned long port = std::stoul(port_text);
  if (port < 1 || port > 65535) {
    *error = urlError(url, "port '" + port_text + "' is not a number in 1..65535");
    return false;
  }
  address->bitrate_bps = 0;
  address->data_bitrate_bps = 0;
  if (question != std::string::npos && !parseUdpBusOptions(url, options, address, error)) return false;
  address->group_host_order = group_host_order;
  address->port = static_cast<uint16_t>(port);
  return true;
}

namespace udp_wire {
namespace {

// The head both versions share: magic, version, flags, dlc (1) or length (2), a zero byte,
// sender id, sequence number, frame id. The data follows at byte 24.
template <typename D>
void putHead(const D& datagram, uint8_t version, uint8_t length, uint8_t* out) {
  std::memcpy(out, kMagic, sizeof(kMagic));
  out[4] = version;
  out[5] = datagram.frame.flags;
  out[6] = length;
  out[7] = 0;
  putLe64(out + 8, datagram.sender_id);
  putLe32(out + 16, datagram.sequence);
  putLe32(out + 20, datagram.frame.id);
}

// The size is the caller's to check; the frame is not validated here.
template <typename D>
DecodeResult getHead(const uint8_t* bytes, uint8_t version, D* datagram, uint8_t* length) {
  if (std::memcmp(bytes, kMagic, sizeof(kMagic)) != 0) return DecodeResult::kBadMagic;
  if (bytes[4] != version) return DecodeResult::kBadVersion;
  if (bytes[7] != 0) return DecodeResult::kBadReserved;
  datagram->frame.flags = bytes[5];
  *length = bytes[6];
  datagram->sender_id = getLe64(bytes + 8);
  datagram->sequence = getLe32(bytes + 16);
  datagram->frame.id = getLe32(bytes + 20);
  return DecodeResult::kOk;
}

}  // namespace

void encode(const Datagram& datagram, uint8_t (&out)[kDatagramSize]) {
  std::memset(out, 0, kDatagramSize);
  putHead(datagram, kVersion, datagram.frame.dlc, out);
  // A remote request carries no data on a real bus either: its dlc is the length asked for.
  if ((datagram.frame.flags & KIWI_CAN_FLAG_RTR) == 0) {
    const std::size_t length = std::min<std::size_t>(datagram.frame.dlc, KIWI_CAN_MAX_DLC);
    std::memcpy(out + 24, datagram.frame.data, length);
  }
}

DecodeResult decode(const uint8_t* bytes, std::size_t size, Datagram* out) {
  if (size != kDatagramSize) return DecodeResult::kWrongSize;
  Datagram datagram;
  const DecodeResult head = getHead(bytes, kVersion, &datagram, &datagram.frame.dlc);
  if (head != DecodeResult::kOk) return head;
  if (validateFrame(datagram.frame) != Status::kOk) return DecodeResult::kInvalidFrame;
  if ((datagram.frame.flags & KIWI_CAN_FLAG_RTR) == 0) std::memcpy(datagram.frame.data, bytes + 24, datagram.frame.dlc);
  *out = datagram;
  return DecodeResult::kOk;
}

std::size_t encodeFd(const FdDatagram& datagram, uint8_t (&out)[kFdDatagramSize]) {
  kiwi_can_frame_t classic{};
  if (toClassicFrame(datagram.frame, &classic)) {
    Datagram classic_datagram;
    classic_datagram.sender_id = datagram.sender_id;
    classic_datagram.sequence = datagram.sequence;
    classic_datagram.frame = classic;
    uint8_t bytes[kDatagramSize];
    encode(classic_datagram, bytes);
    std::memset(out, 0, kFdDatagramSize);
    std::memcpy(out, bytes, kDatagramSize);
    return kDatagramSize;
  }
  std::memset(out, 0, kFdDatagramSize);
  putHead(datagram, kFdVersion, datagram.frame.length, out);
  std::memcpy(out + 24, datagram.frame.data, std::min<std::size_t>(datagram.frame.length, kCanFdMaxLength));
  return kFdDatagramSize;
}

DecodeResult decodeFd(const uint8_t* bytes, std::size_t size, FdDatagram* out) {
  if (size == kDatagramSize) {
    Datagram classic;
    const DecodeResult result = decode(bytes, size, &classic);
    if (result != DecodeResult::kOk) return result;
    out->sender_id = classic.sender_id;
    out->sequence = classic.sequence;
    out->frame = toFdFrame(classic.frame);
    return DecodeResult::kOk;
  }
  if (size != kFdDatagramSize) return DecodeResult::kWrongSize;
  FdDatagram datagram;
  const DecodeResult head = getHead(bytes, kFdVersion, &datagram, &datagram.frame.length);
  if (head != DecodeResult::kOk) return head;
  if ((datagram.frame.flags & kFdFlagFd) == 0 || !isValidFdFrame(datagram.frame)) return DecodeResult::kInvalidFrame;
  std::memcpy(datagram.frame.data, bytes + 24, datagram.frame.length);
  *out = datagram;
  return DecodeResult::kOk;
}

}  // namespace udp_wire

std::unique_ptr<UdpBusTransport> UdpBusTransport::open(const std::string& url, std::string* error) {
  UdpBusAddress address;
  if (!parseUdpBusUrl(url, &address, error)) return nullptr;

  auto fail = [&](int fd, const char* step) -> std::unique_ptr<UdpBusTransport> {
    const int saved_errno = errno;
    if (fd >= 0) ::close(fd);
    *error = urlError(url, std::string(step) + ": " + errnoText(saved_errno));
    return nullptr;
  };

  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(fd, "socket");
  const int on = 1;
  const int off = 0;
  // Several processes (and several endpoints per process) share one group:port.
  if (::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &on, sizeof(on)) != 0) return fail(fd, "SO_REUSEADDR");
  if (::setsockopt(fd, SOL_SOCKET, SO_REUSEPORT, &on, sizeof(on)) != 0) return fail(fd, "SO_REUSEPORT");

  in_addr loopback{};
  loopback.s_addr = htonl(INADDR_LOOPBACK);
  // Bound to the group address, not INADDR_ANY, so unicast traffic to the port and
  // other groups on the same port never reach this bus.
  sockaddr_in bind_address{};
  bind_address.sin_family = AF_INET;
  bind_address.sin_port = htons(address.port);
  bind_address.sin_addr.s_addr = htonl(address.group_host_order);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&bind_address), sizeof(bind_address)) != 0) return fail(fd, "bind");

  ip_mreqn membership{};
  membership.imr_multiaddr.s_addr = htonl(address.group_host_order);
  membership.imr_address = loopback;
  membership.imr_ifindex = 0;
  if (::setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &membership, sizeof(membership)) != 0) {
    return fail(fd, "joining the group on 127.0.0.1");
  }
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_IF, &loopback, sizeof(loopback)) != 0) {
    return fail(fd, "IP_MULTICAST_IF 127.0.0.1");
  }
  // Loop on: the other endpoints are on this host. TTL 0: the datagram is only
  // looped back locally and never put on any wire (and not seen twice on lo).
  const unsigned char loop_on = 1;
  const unsigned char ttl = 0;
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop_on, sizeof(loop_on)) != 0) return fail(fd, "IP_MULTICAST_LOOP");
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)) != 0) return fail(fd, "IP_MULTICAST_TTL");
  // Only the group we joined, not every group some other socket on the host joined.
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_ALL, &off, sizeof(off)) != 0) return fail(fd, "IP_MULTICAST_ALL");

  uint64_t sender_id = 0;
  if (!randomSenderId(&sender_id)) return fail(fd, "getrandom");
  if (address.bitrate_bps == 0) {
    std::unique_ptr<UdpBusTransport> transport(new UdpBusTransport(fd, address, sender_id, url));
    transport->own_filter_in_kernel_ = attachOwnSenderFilter(fd, sender_id);
    return transport;
  }
  // With a bitrate our own frames stay in: they contend for the wire like everyone's, and
  // receive() drops them once they are through. Arrival stamps from the kernel, so a frame
  // read late still goes on the wire when it came.
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) != 0) return fail(fd, "SO_TIMESTAMPNS");
  const int timer_fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (timer_fd < 0) return fail(fd, "timerfd_create");
  const int epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
  if (epoll_fd < 0) {
    ::close(timer_fd);
    return fail(fd, "epoll_create1");
  }
  epoll_event socket_event{};
  socket_event.events = EPOLLIN;
  socket_event.data.fd = fd;
  epoll_event timer_event{};
  timer_event.events = EPOLLIN;
  timer_event.data.fd = timer_fd;
  if (::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &socket_event) != 0 ||
      ::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, timer_fd, &timer_event) != 0) {
    ::close(timer_fd);
    ::close(epoll_fd);
    return fail(fd, "epoll_ctl");
  }
  std::unique_ptr<UdpBusTransport> transport(new UdpBusTransport(fd, address, sender_id, url));
  transport->wire_ = std::make_unique<WireBus>(makeWireBus(address.bitrate_bps, true, address.data_bitrate_bps));
  transport->timer_fd_ = timer_fd;
  transport->epoll_fd_ = epoll_fd;
  return transport;
}

// Our own datagrams come back through the multicast loop. A classic socket filter drops
// them in the kernel (before they are queued), so a control cycle does not read back its
// own frames: it sees the datagram from the UDP header on, the sender id at header (8) +
// offset 8, loaded as two big-endian words of the little-endian id's bytes. Best effort:
// without it receive() drops them.
bool UdpBusTransport::attachOwnSenderFilter(int fd, uint64_t sender_id) {
  uint8_t id[8];
  for (int i = 0; i < 8; ++i) id[i] = static_cast<uint8_t>(sender_id >> (8 * i));
  const uint32_t first = (uint32_t(id[0]) << 24) | (uint32_t(id[1]) << 16) | (uint32_t(id[2]) << 8) | id[3];
  const uint32_t second = (uint32_t(id[4]) << 24) | (uint32_t(id[5]) << 16) | (uint32_t(id[6]) << 8) | id[7];
  constexpr uint32_t kUdpHeader = 8, kSenderOffset = 8;
  sock_filter code[] = {
      // A load past the end would drop the datagram: keep short ones for decode() to count.
      BPF_STMT(BPF_LD | BPF_W | BPF_LEN, 0),
      BPF_JUMP(BPF_JMP | BPF_JGE | BPF_K, kUdpHeader + kSenderOffset + 8, 0, 4),
      BPF_STMT(BPF_LD | BPF_W | BPF_ABS, kUdpHeader + kSenderOffset),
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, first, 0, 2),
      BPF_STMT(BPF_LD | BPF_W | BPF_ABS, kUdpHeader + kSenderOffset + 4),
      BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, second, 1, 0),
      BPF_STMT(BPF_RET | BPF_K, 0xFFFFFFFFu),  // keep the whole datagram
      BPF_STMT(BPF_RET | BPF_K, 0u),           // ours: drop
  };
  sock_fprog program{static_cast<unsigned short>(sizeof(code) / sizeof(code[0])), code};
  return ::setsockopt(fd, SOL_SOCKET, SO_ATTACH_FILTER, &program, sizeof(program)) == 0;
}

UdpBusTransport::UdpBusTransport(int socket_fd, const UdpBusAddress& address, uint64_t sender_id, std::string url)
    : socket_fd_(socket_fd), address_(address), sender_id_(sender_id), url_(std::move(url)) {
  for (std::size_t k = 0; k < kBatch; ++k) {
    rx_vectors_[k] = {rx_buffers_[k].data(), rx_buffers_[k].size()};
    rx_messages_[k].msg_hdr.msg_iov = &rx_vectors_[k];
    rx_messages_[k].msg_hdr.msg_iovlen = 1;
  }
}

UdpBusTransport::~UdpBusTransport() {
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
  if (timer_fd_ >= 0) ::close(timer_fd_);
  ::close(socket_fd_);
}

Status UdpBusTransport::send(const kiwi_can_frame_t& frame) {
  if (validateFrame(frame) != Status::kOk) {
    bump(counters_.invalid_frames_rejected);
    return Status::kInvalidFrame;
  }
  return sendFd(toFdFrame(frame));
}

std::size_t UdpBusTransport::encodeNext(const CanFdFrame& frame, uint8_t (&bytes)[udp_wire::kFdDatagramSize]) {
  udp_wire::FdDatagram datagram;
  datagram.sender_id = sender_id_;
  datagram.sequence = next_sequence_.fetch_add(1, std::memory_order_relaxed);
  datagram.frame = frame;
  return udp_wire::encodeFd(datagram, bytes);
}

sockaddr_in UdpBusTransport::groupAddress() const {
  sockaddr_in destination{};
  destination.sin_family = AF_INET;
  destination.sin_port = htons(address_.port);
  destination.sin_addr.s_addr = htonl(address_.group_host_order);
  return destination;
}

Status UdpBusTransport::sendFd(const CanFdFrame& frame) {
  if (!isValidFdFrame(frame)) {
    bump(counters_.invalid_frames_rejected);
    return Status::kInvalidFrame;
  }
  uint8_t bytes[udp_wire::kFdDatagramSize];
  const std::size_t size = encodeNext(frame, bytes);
  sockaddr_in destination = groupAddress();
  for (;;) {
    const ssize_t sent = ::sendto(socket_fd_, bytes, size, MSG_DONTWAIT | MSG_NOSIGNAL,
                                  reinterpret_cast<sockaddr*>(&destination), sizeof(destination));
    if (sent == static_cast<ssize_t>(size)) {
      bump(counters_.frames_sent);
      return Status::kOk;
    }
    if (sent < 0 && errno == EINTR) continue;
    return countSendErrno(sent < 0 ? errno : EMSGSIZE);
  }
}

int UdpBusTransport::sendBatch(const kiwi_can_frame_t* frames, int count, Status* statuses) {
  sockaddr_in destination = groupAddress();
  return detail::sendFrameBatches<udp_wire::kFdDatagramSize>(
      socket_fd_, &destination, sizeof(destination), frames, count, statuses,
      [this](const kiwi_can_frame_t& frame, uint8_t (&bytes)[udp_wire::kFdDatagramSize]) -> std::size_t {
        if (validateFrame(frame) != Status::kOk) {
          bump(counters_.invalid_frames_rejected);
          return 0;
        }
        return encodeNext(toFdFrame(frame), bytes);
      },
      [this](int errno_value) { return sentOrError(errno_value); });
}

void UdpBusTransport::trackSequence(uint64_t sender_id, uint32_t sequence) {
  PeerSequence* free_slot = nullptr;
  for (PeerSequence& peer : peers_) {
    if (peer.used && peer.sender_id == sender_id) {
      const uint32_t missing = sequence - peer.last_sequence - 1;  // wraps like the counter
      // A huge jump means reordering or a duplicate, not ~4e9 lost datagrams.
      if (missing != 0 && missing < (1u << 31)) sequence_gaps_.fetch_add(missing, std::memory_order_relaxed);
      peer.last_sequence = sequence;
      return;
    }
    if (!peer.used && free_slot == nullptr) free_slot = &peer;
  }
  if (free_slot != nullptr) {
    free_slot->used = true;
    free_slot->sender_id = sender_id;
    free_slot->last_sequence = sequence;
  }
}

bool UdpBusTransport::handOut(const CanFdFrame& frame, bool accept_fd, CanFdFrame& out) {
  if (!accept_fd && (frame.flags & kFdFlagFd)) {
    bump(counters_.fd_frames_skipped);
    return false;
  }
  if (frame.flags & KIWI_CAN_FLAG_ERROR) bump(counters_.error_frames_received);
  bump(counters_.frames_received);
  out = frame;
  return true;
}

Status UdpBusTransport::receiveAny(CanFdFrame& out, std::chrono::microseconds timeout, bool accept_fd) {
  if (wire_) return receiveOnWire(out, timeout, accept_fd);
  const detail::Deadline deadline = detail::Deadline::after(timeout);
  for (;;) {
    if (rx_next_ == rx_count_) {
      const int got = ::recvmmsg(socket_fd_, rx_messages_.data(), kBatch, MSG_DONTWAIT, nullptr);
      if (got <= 0) {
        int error_errno = 0;
        const Status status = detail::afterFailedRecv(got < 0 ? errno : EAGAIN, socket_fd_, deadline, timeout, &error_errno);
        if (status == Status::kOk) continue;
        return status == Status::kError ? countReceiveErrno(error_errno) : status;
      }
      for (int k = 0; k < got; ++k)  // a truncated datagram was longer than the buffer: wrong size
        rx_sizes_[k] = (rx_messages_[k].msg_hdr.msg_flags & MSG_TRUNC) ? rx_buffers_[k].size() + 1 : rx_messages_[k].msg_len;
      rx_count_ = static_cast<std::size_t>(got);
      rx_next_ = 0;
    }
    const std::size_t k = rx_next_++;
    udp_wire::FdDatagram datagram;
    if (udp_wire::decodeFd(rx_buffers_[k].data(), rx_sizes_[k], &datagram) != udp_wire::DecodeResult::kOk) {
      bump(counters_.malformed_dropped);
      continue;
    }
    if (datagram.sender_id == sender_id_) {
      bump(own_frames_dropped_);
      continue;
    }
    trackSequence(datagram.sender_id, datagram.sequence);
    if (handOut(datagram.frame, accept_fd, out)) return Status::kOk;
  }
}

int UdpBusTransport::drainIntoWire() {
  for (;;) {
    for (std::size_t k = 0; k < kBatch; ++k) {
      rx_messages_[k].msg_hdr.msg_control = rx_control_[k].data();
      rx_messages_[k].msg_hdr.msg_controllen = rx_control_[k].size();
    }
    const int got = ::recvmmsg(socket_fd_, rx_messages_.data(), kBatch, MSG_DONTWAIT, nullptr);
    if (got < 0) {
      if (errno == EINTR) continue;
      return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : errno;
    }
    if (got == 0) return 0;
    const int64_t now_ns = monotonicNs();
    const int64_t realtime_minus_monotonic_ns = realtimeNs() - now_ns;
    for (int k = 0; k < got; ++k) {
      const msghdr& header = rx_messages_[k].msg_hdr;
      const std::size_t size = (header.msg_flags & MSG_TRUNC) ? rx_buffers_[k].size() + 1 : rx_messages_[k].msg_len;
      udp_wire::FdDatagram datagram;
      if (udp_wire::decodeFd(rx_buffers_[k].data(), size, &datagram) != udp_wire::DecodeResult::kOk) {
        bump(counters_.malformed_dropped);
        continue;
      }
      int64_t arrived_ns = now_ns;
      for (cmsghdr* c = CMSG_FIRSTHDR(&header); c != nullptr; c = CMSG_NXTHDR(const_cast<msghdr*>(&header), c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
          timespec stamp{};
          std::memcpy(&stamp, CMSG_DATA(c), sizeof(stamp));
          const int64_t stamp_ns = static_cast<int64_t>(stamp.tv_sec) * 1000000000 + stamp.tv_nsec;
          arrived_ns = std::min(now_ns, stamp_ns - realtime_minus_monotonic_ns);
        }
      }
      const bool own = datagram.sender_id == sender_id_;
      if (!own) trackSequence(datagram.sender_id, datagram.sequence);
      bump(wire_frames_offered_);
      if (!wireOffer(*wire_, datagram.frame, arrived_ns, datagram.sender_id, own)) {
        bump(wire_overflow_dropped_);
        bump(counters_.receive_overflow_dropped);
      }
    }
    if (static_cast<std::size_t>(got) < kBatch) return 0;
  }
}

void UdpBusTransport::armTimer() {
  const int64_t next_ns = wireNextEventNs(*wire_);
  itimerspec setting{};  // all zero: disarmed
  if (next_ns != INT64_MAX) {
    const int64_t at_ns = std::max<int64_t>(next_ns, 1);  // 0 would disarm; a past time fires at once
    setting.it_value.tv_sec = static_cast<time_t>(at_ns / 1000000000);
    setting.it_value.tv_nsec = static_cast<long>(at_ns % 1000000000);
  }
  ::timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &setting, nullptr);
}

Status UdpBusTransport::receiveOnWire(CanFdFrame& out, std::chrono::microseconds timeout, bool accept_fd) {
  const bool unbounded = timeout.count() < 0;
  const int64_t deadline_ns = monotonicNs() + std::max<int64_t>(timeout.count(), 0) * 1000;
  uint64_t expirations = 0;
  while (::read(timer_fd_, &expirations, sizeof(expirations)) < 0 && errno == EINTR) {
  }
  for (;;) {
    const int drain_errno = drainIntoWire();
    if (drain_errno != 0) {
      armTimer();
      return countReceiveErrno(drain_errno);
    }
    const int64_t now_ns = monotonicNs();
    wireAdvance(*wire_, now_ns);
    WireEntry entry;
    while (wirePopDue(*wire_, now_ns, &entry)) {
      if (entry.own) {
        bump(own_frames_dropped_);
        continue;
      }
      if (!handOut(entry.frame, accept_fd, out)) continue;
      armTimer();
      return Status::kOk;
    }
    if (!unbounded && now_ns >= deadline_ns) {
      armTimer();
      return timeout.count() == 0 ? Status::kWouldBlock : Status::kTimeout;
    }
    // Sleep until a datagram comes, the next frame is due or the deadline passes.
    const int64_t wake_ns = std::min(wireNextEventNs(*wire_), unbounded ? INT64_MAX : deadline_ns);
    detail::Deadline wake{wake_ns == INT64_MAX, {}};
    if (!wake.unbounded)  // steady_clock is CLOCK_MONOTONIC
      wake.at = std::chrono::steady_clock::time_point(
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::nanoseconds(wake_ns)));
    if (detail::waitReadable(socket_fd_, wake) == detail::WaitResult::kError) {
      const int wait_errno = errno;
      armTimer();
      return countReceiveErrno(wait_errno);
    }
  }
}

UdpBusStats UdpBusTransport::udpStats() const {
  UdpBusStats out;
  out.own_frames_dropped = own_frames_dropped_.load(std::memory_order_relaxed);
  out.sequence_gaps = sequence_gaps_.load(std::memory_order_relaxed);
  out.bitrate_bps = address_.bitrate_bps;
  out.data_bitrate_bps = address_.data_bitrate_bps;
  out.wire_overflow_dropped = wire_overflow_dropped_.load(std::memory_order_relaxed);
  out.wire_frames_offered = wire_frames_offered_.load(std::memory_order_relaxed);
  return out;
}

std::string UdpBusTransport::describe() const {
  char sender[32];
  std::snprintf(sender, sizeof(sender), "%016llx", static_cast<unsigned long long>(sender_id_));
  return url_ + " (udp multicast bus on lo, sender " + sender + ")";
}

}  // namespace can
}  // namespace kiwi_controller

// Userspace CAN bus for machines whose kernel has no CAN: every endpoint joins
// one IPv4 multicast group on the loopback interface, so a datagram sent by one
// process reaches every other endpoint on the host and nothing leaves the host.
#ifndef KIWI_CONTROLLER_CAN_UDP_BUS_TRANSPORT_H
#define KIWI_CONTROLLER_CAN_UDP_BUS_TRANSPORT_H

#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/wire_model.h"

namespace kiwi_controller {
namespace can {

struct UdpBusAddress {
  uint32_t group_host_order = 0;  // 239.0.0.0/8
  uint16_t port = 0;              // 1..65535
  uint32_t bitrate_bps = 0;       // ?bitrate=N (10000..1000000); 0 = no wire model
  uint32_t data_bitrate_bps = 0;  // &dbitrate=D (bitrate..8000000): CAN FD data phase; 0 = bitrate
};

// The lowest and highest ?bitrate= accepted (CiA 301's range of classical CAN bitrates).
constexpr uint32_t kUdpBusMinBitrateBps = 10000;
constexpr uint32_t kUdpBusMaxBitrateBps = 1000000;
// The highest &dbitrate= (CAN FD transceivers' common limit); the lowest is the bitrate.
constexpr uint32_t kUdpBusMaxDataBitrateBps = 8000000;

// Parses "udp://239.X.Y.Z:PORT", "udp://239.X.Y.Z:PORT?bitrate=N" (N bit/s, digits
// only) or "...?bitrate=N&dbitrate=D" (the CAN FD data phase of BRS frames at D bit/s,
// N <= D <= 8000000; dbitrate needs bitrate). On failure returns false and sets *error
// to "can_interface '<url>': <reason>".
bool parseUdpBusUrl(const std::string& url, UdpBusAddress* address, std::string* error);

// Fixed 32-byte datagram, all integers little-endian:
//   off size field
//     0   4  magic "KCAN" (0x4B 0x43 0x41 0x4E)
//     4   1  version (kUdpWireVersion)
//     5   1  flags (KIWI_CAN_FLAG_*)
//     6   1  dlc (0..8)
//     7   1  reserved, 0
//     8   8  sender id (random per endpoint)
//    16   4  sequence number (per sender, +1 per datagram, wraps)
//    20   4  CAN id (without flag bits)
//    24   8  data; bytes past dlc, and all 8 of an RTR frame, are 0
// A CAN FD frame (kFdFlagFd) goes in the 88-byte FD datagram: the same header with version
// kFdVersion, flags with kFdFlagFd (and kFdFlagBrs / kFdFlagEsi), byte 6 the length (a valid
// FD length 0..64), and 64 data bytes at 24; bytes past the length are 0. A classical
// frame always goes in the 32-byte datagram, so classical-only readers see classical
// traffic unchanged.
namespace udp_wire {
constexpr std::size_t kDatagramSize = 32;
constexpr uint8_t kMagic[4] = {0x4B, 0x43, 0x41, 0x4E};
constexpr uint8_t kVersion = 1;

struct Datagram {
  uint64_t sender_id = 0;
  uint32_t sequence = 0;
  kiwi_can_frame_t frame{};
};

void encode(const Datagram& datagram, uint8_t (&out)[kDatagramSize]);

enum class DecodeResult { kOk, kWrongSize, kBadMagic, kBadVersion, kBadReserved, kInvalidFrame };
DecodeResult decode(const uint8_t* bytes, std::size_t size, Datagram* out);

constexpr std::size_t kFdDatagramSize = 88;
constexpr uint8_t kFdVersion = 2;

struct FdDatagram {
  uint64_t sender_id = 0;
  uint32_t sequence = 0;
  CanFdFrame frame{};  // classical or FD
};

// A classical frame as the 32-byte datagram, an FD frame as the 88-byte one; returns the
// size written to out.
std::size_t encodeFd(const FdDatagram& datagram, uint8_t (&out)[kFdDatagramSize]);
// Either datagram. Version 1 must be 32 bytes, version 2 88 bytes and an FD frame.
DecodeResult decodeFd(const uint8_t* bytes, std::size_t size, FdDatagram* out);
}  // namespace udp_wire

// What only the UDP bus counts (its general counters are in stats()).
struct UdpBusStats {
  uint64_t own_frames_dropped = 0;  // our own looped-back datagrams dropped by receive()
  uint64_t sequence_gaps = 0;       // datagrams missing in a sender's sequence
  // With ?bitrate=: frames that found the wire model's queue (WireBus::kCapacity, this
  // endpoint's view of the bus) full; they are in stats().receive_overflow_dropped too.
  uint64_t wire_overflow_dropped = 0;
  uint64_t wire_frames_offered = 0;  // frames (own looped-back copies included) offered to it
  uint32_t bitrate_bps = 0;          // 0: no wire model
  uint32_t data_bitrate_bps = 0;     // the FD data phase's; 0: bitrate_bps
};

class UdpBusTransport : public SharedReceiveTransport {
 public:
  // Opens an endpoint on the bus; nullptr and *error on failure.
  static std::unique_ptr<UdpBusTransport> open(const std::string& url, std::string* error);
  ~UdpBusTransport() override;

  UdpBusTransport(const UdpBusTransport&) = delete;
  UdpBusTransport& operator=(const UdpBusTransport&) = delete;

  Status send(const kiwi_can_frame_t& frame) override;
  // One thread receives (receive(), receiveFd()): the datagrams of one recvmmsg are handed
  // out one per call. With ?bitrate=, a frame is handed out at its wire end time
  // (wire_model.h), not before.
  // CAN FD: both kinds of frame; with ?bitrate= an FD frame occupies the wire for its
  // arbitration phase at the bitrate and, with BRS, its data phase at the dbitrate.
  Status sendFd(const CanFdFrame& frame) override;
  // One sendmmsg per batch (up to 32 frames): a control cycle's frames in one system call.
  int sendBatch(const kiwi_can_frame_t* frames, int count, Status* statuses) override;
  bool carriesFd() const override { return true; }
  // Without a bitrate the socket; with one an epoll descriptor over the socket and a
  // timer armed at the next wire event, so it is readable when a datagram arrived or a
  // held frame became due, and not while a held frame waits for its time.
  int pollFd() const override { return epoll_fd_ >= 0 ? epoll_fd_ : socket_fd_; }
  std::string describe() const override;

  uint64_t senderId() const { return sender_id_; }
  UdpBusStats udpStats() const;
  // True when the kernel drops our own looped-back datagrams (a socket filter on the
  // sender id); otherwise receive() drops them and counts udpStats().own_frames_dropped.
  bool ownFramesFilteredInKernel() const { return own_filter_in_kernel_; }

 private:
  UdpBusTransport(int socket_fd, const UdpBusAddress& address, uint64_t sender_id, std::string url);
  // Both receive paths; accept_fd false: FD frames are counted (fd_frames_skipped), not handed out.
  Status receiveAny(CanFdFrame& out, std::chrono::microseconds timeout, bool accept_fd) override;
  // Both paths' last step: false for an FD frame while !accept_fd (counted, not handed
  // out); else counts the frame and copies it to out.
  bool handOut(const CanFdFrame& frame, bool accept_fd, CanFdFrame& out);
  // The wire model's receive path (bitrate set).
  Status receiveOnWire(CanFdFrame& out, std::chrono::microseconds timeout, bool accept_fd);
  // Reads every queued datagram into the wire model at its kernel arrival time; 0 or errno.
  int drainIntoWire();
  void armTimer();
  // Tracks the last sequence number per peer to count lost datagrams; a fixed
  // table keeps receive() allocation-free (peers beyond it are simply not tracked).
  void trackSequence(uint64_t sender_id, uint32_t sequence);
  static bool attachOwnSenderFilter(int fd, uint64_t sender_id);
  // The next datagram (sequence number taken) of `frame` into bytes; its size.
  std::size_t encodeNext(const CanFdFrame& frame, uint8_t (&bytes)[udp_wire::kFdDatagramSize]);
  sockaddr_in groupAddress() const;

  struct PeerSequence {
    uint64_t sender_id = 0;
    uint32_t last_sequence = 0;
    bool used = false;
  };
  static constexpr std::size_t kTrackedPeers = 32;

  // Up to kBatch datagrams per recvmmsg: a control cycle reads its bus in one system call.
  static constexpr std::size_t kBatch = 16;
  // Receive buffers one byte longer than a datagram, so an oversized one shows as the
  // wrong size rather than a truncated valid one.
  using RxBuffer = std::array<uint8_t, udp_wire::kFdDatagramSize + 1>;

  int socket_fd_;
  UdpBusAddress address_;
  uint64_t sender_id_;
  std::string url_;
  bool own_filter_in_kernel_ = false;
  std::array<RxBuffer, kBatch> rx_buffers_{};
  std::array<iovec, kBatch> rx_vectors_{};     // one per buffer, set up once
  std::array<mmsghdr, kBatch> rx_messages_{};  // recvmmsg's headers over rx_vectors_
  std::array<std::size_t, kBatch> rx_sizes_{};
  std::size_t rx_count_ = 0, rx_next_ = 0;
  // Bitrate only: the arrival stamps (SO_TIMESTAMPNS), the model, the timer and epoll fds.
  using ControlBuffer = std::array<char, CMSG_SPACE(sizeof(timespec))>;
  std::array<ControlBuffer, kBatch> rx_control_{};
  std::unique_ptr<WireBus> wire_;
  int timer_fd_ = -1;
  int epoll_fd_ = -1;
  std::atomic<uint64_t> wire_overflow_dropped_{0};
  std::atomic<uint64_t> wire_frames_offered_{0};
  std::atomic<uint32_t> next_sequence_{0};
  std::atomic<uint64_t> own_frames_dropped_{0};
  std::atomic<uint64_t> sequence_gaps_{0};
  std::array<PeerSequence, kTrackedPeers> peers_{};
};

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_UDP_BUS_TRANSPORT_H

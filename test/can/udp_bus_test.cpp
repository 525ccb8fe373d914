// UDP multicast bus: frames between endpoints in one process and across fork(),
// own frames not echoed, validation on send, malformed datagrams counted.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/random.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <string>
#include <vector>

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"
#include "support/unique_bus.hpp"

namespace kc = kiwi_controller::can;
using std::chrono::microseconds;

namespace {

using kiwi_test::uniqueBusUrl;

// Bounded wait for frames that must arrive; loopback delivery takes microseconds.
constexpr microseconds kArrivalTimeout_us{2000000};

std::vector<kiwi_can_frame_t> everyFrameKind() {
  const uint8_t bytes[8] = {0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF};
  std::vector<kiwi_can_frame_t> frames = {
      kc::makeFrame(0x123, 0, 8, bytes),                       // 11-bit, 8 bytes
      kc::makeFrame(0x7FF, 0, 0),                              // largest 11-bit id, dlc 0
      kc::makeFrame(0x000, 0, 1, bytes),                       // id 0
      kc::makeFrame(0x1FFFFFFF, KIWI_CAN_FLAG_EXTENDED, 8, bytes),  // largest 29-bit id
      kc::makeFrame(0x00000800, KIWI_CAN_FLAG_EXTENDED, 0),         // 29-bit id above 11 bits, dlc 0
      kc::makeFrame(0x321, KIWI_CAN_FLAG_RTR, 0),                   // RTR, 11-bit
      kc::makeFrame(0x18DAF110, KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR, 8),  // RTR, 29-bit, asks 8
      kc::makeFrame(0x40, KIWI_CAN_FLAG_ERROR, 8, bytes),           // error frame (CAN_ERR_BUSOFF class)
  };
  for (uint8_t dlc = 0; dlc <= 8; ++dlc) frames.push_back(kc::makeFrame(0x600 + dlc, 0, dlc, bytes));
  return frames;
}

// A raw socket that writes arbitrary datagrams onto the bus, as a foreign or
// broken sender would.
class RawBusWriter {
 public:
  explicit RawBusWriter(const std::string& url) {
    std::string error;
    EXPECT_TRUE(kc::parseUdpBusUrl(url, &address_, &error)) << error;
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    EXPECT_GE(fd_, 0);
    in_addr loopback{};
    loopback.s_addr = htonl(INADDR_LOOPBACK);
    const unsigned char ttl = 0;
    const unsigned char loop = 1;
    EXPECT_EQ(::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_IF, &loopback, sizeof(loopback)), 0);
    EXPECT_EQ(::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)), 0);
    EXPECT_EQ(::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop)), 0);
  }
  ~RawBusWriter() { ::close(fd_); }

  void write(const uint8_t* bytes, std::size_t size) {
    sockaddr_in destination{};
    destination.sin_family = AF_INET;
    destination.sin_port = htons(address_.port);
    destination.sin_addr.s_addr = htonl(address_.group_host_order);
    ASSERT_EQ(::sendto(fd_, bytes, size, 0, reinterpret_cast<sockaddr*>(&destination), sizeof(destination)),
              static_cast<ssize_t>(size));
  }

  void writeDatagram(uint64_t sender_id, uint32_t sequence, const kiwi_can_frame_t& frame) {
    kc::udp_wire::Datagram datagram;
    datagram.sender_id = sender_id;
    datagram.sequence = sequence;
    datagram.frame = frame;
    uint8_t bytes[kc::udp_wire::kDatagramSize];
    kc::udp_wire::encode(datagram, bytes);
    write(bytes, sizeof(bytes));
  }

 private:
  kc::UdpBusAddress address_;
  int fd_ = -1;
};

void expectReceives(kc::Transport& transport, const kiwi_can_frame_t& expected) {
  kiwi_can_frame_t got{};
  ASSERT_EQ(transport.receive(got, kArrivalTimeout_us), kc::Status::kOk) << transport.describe();
  EXPECT_TRUE(kc::framesEqual(got, expected)) << "got " << kc::formatFrame(got) << ", expected " << kc::formatFrame(expected);
}

void expectNothingPending(kc::Transport& transport) {
  kiwi_can_frame_t got{};
  EXPECT_EQ(transport.receive(got, microseconds(0)), kc::Status::kWouldBlock) << "unexpected " << kc::formatFrame(got);
}

}  // namespace

TEST(UdpWire, EncodesTheDocumentedLayout) {
  kc::udp_wire::Datagram datagram;
  datagram.sender_id = 0x0102030405060708ull;
  datagram.sequence = 0xA1B2C3D4u;
  const uint8_t bytes[3] = {0xDE, 0xAD, 0x42};
  datagram.frame = kc::makeFrame(0x1ABCDEF0, KIWI_CAN_FLAG_EXTENDED, 3, bytes);
  uint8_t encoded[kc::udp_wire::kDatagramSize];
  kc::udp_wire::encode(datagram, encoded);
  const uint8_t expected[32] = {'K', 'C', 'A', 'N', 1, KIWI_CAN_FLAG_EXTENDED, 3, 0,
                                0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01,
                                0xD4, 0xC3, 0xB2, 0xA1, 0xF0, 0xDE, 0xBC, 0x1A,
                                0xDE, 0xAD, 0x42, 0, 0, 0, 0, 0};
  EXPECT_EQ(std::memcmp(encoded, expected, sizeof(expected)), 0);

  kc::udp_wire::Datagram decoded;
  ASSERT_EQ(kc::udp_wire::decode(encoded, sizeof(encoded), &decoded), kc::udp_wire::DecodeResult::kOk);
  EXPECT_EQ(decoded.sender_id, 0x0102030405060708ull);
  EXPECT_EQ(decoded.sequence, 0xA1B2C3D4u);
  EXPECT_TRUE(kc::framesEqual(decoded.frame, datagram.frame));
}

TEST(UdpWire, RejectsEachKindOfMalformedDatagram) {
  kc::udp_wire::Datagram datagram;
  datagram.frame = kc::makeFrame(0x100, 0, 2);
  uint8_t good[kc::udp_wire::kDatagramSize];
  kc::udp_wire::encode(datagram, good);
  kc::udp_wire::Datagram out;
  using R = kc::udp_wire::DecodeResult;
  EXPECT_EQ(kc::udp_wire::decode(good, 31, &out), R::kWrongSize);
  auto mutated = [&](std::size_t offset, uint8_t value) {
    uint8_t copy[kc::udp_wire::kDatagramSize];
    std::memcpy(copy, good, sizeof(copy));
    copy[offset] = value;
    return kc::udp_wire::decode(copy, sizeof(copy), &out);
  };
  EXPECT_EQ(mutated(0, 'X'), R::kBadMagic);
  EXPECT_EQ(mutated(4, 2), R::kBadVersion);
  EXPECT_EQ(mutated(7, 1), R::kBadReserved);
  EXPECT_EQ(mutated(6, 9), R::kInvalidFrame);      // dlc 9
  EXPECT_EQ(mutated(21, 0x08), R::kInvalidFrame);  // 11-bit frame with id 0x800
  EXPECT_EQ(mutated(5, 0x80), R::kInvalidFrame);   // unknown flag bit
  EXPECT_EQ(mutated(6, 8), R::kOk);
}

TEST(UdpBus, TwoEndpointsCarryEveryFrameKindAndDoNotEchoOwnFrames) {
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  ASSERT_NE(a->senderId(), b->senderId());

  const auto frames = everyFrameKind();
  for (const auto& frame : frames) {
    ASSERT_EQ(a->send(frame), kc::Status::kOk) << kc::formatFrame(frame);
    expectReceives(*b, frame);
  }
  // The other direction, and RTR data bytes are not carried.
  const uint8_t junk[4] = {1, 2, 3, 4};
  ASSERT_EQ(b->send(kc::makeFrame(0x55, KIWI_CAN_FLAG_RTR, 4, junk)), kc::Status::kOk);
  kiwi_can_frame_t rtr{};
  ASSERT_EQ(a->receive(rtr, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(rtr.id, 0x55u);
  EXPECT_EQ(rtr.flags, KIWI_CAN_FLAG_RTR);
  EXPECT_EQ(rtr.dlc, 4);
  EXPECT_EQ(rtr.data[0], 0);

  // a's own datagrams were looped back and dropped by its socket filter in the kernel:
  // receive() never saw them.
  EXPECT_TRUE(a->ownFramesFilteredInKernel());
  EXPECT_TRUE(b->ownFramesFilteredInKernel());
  expectNothingPending(*a);
  expectNothingPending(*b);
  const kc::TransportStats a_stats = a->stats();
  const kc::TransportStats b_stats = b->stats();
  EXPECT_EQ(a_stats.frames_sent, frames.size());
  EXPECT_EQ(a->udpStats().own_frames_dropped, 0u);
  EXPECT_EQ(a_stats.frames_received, 1u);
  EXPECT_EQ(b_stats.frames_received, frames.size());
  EXPECT_EQ(b->udpStats().own_frames_dropped, 0u);
  EXPECT_EQ(b_stats.error_frames_received, 1u);
  EXPECT_EQ(b->udpStats().sequence_gaps, 0u);
  EXPECT_EQ(b_stats.malformed_dropped, 0u);
}

TEST(UdpBus, ThreeEndpointsEachFrameReachesBothOthersOnce) {
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  auto c = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b && c);
  kc::Transport* endpoints[3] = {a.get(), b.get(), c.get()};
  for (int sender = 0; sender < 3; ++sender) {
    const uint8_t payload[2] = {static_cast<uint8_t>(sender), 0x5A};
    const auto frame = kc::makeFrame(0x1000 + sender, KIWI_CAN_FLAG_EXTENDED, 2, payload);
    ASSERT_EQ(endpoints[sender]->send(frame), kc::Status::kOk);
    for (int receiver = 0; receiver < 3; ++receiver) {
      if (receiver != sender) expectReceives(*endpoints[receiver], frame);
    }
  }
  // One sentinel from a, so "nothing else arrived" is checked without sleeping:
  // the sentinel must be the very next frame at b and c.
  const auto sentinel = kc::makeFrame(0x7AA, 0, 0);
  ASSERT_EQ(a->send(sentinel), kc::Status::kOk);
  expectReceives(*b, sentinel);
  expectReceives(*c, sentinel);
  for (kc::Transport* endpoint : endpoints) {
    expectNothingPending(*endpoint);
  }
  EXPECT_EQ(a->stats().frames_received, 2u);
  EXPECT_EQ(b->stats().frames_received, 3u);
  EXPECT_EQ(c->stats().frames_received, 3u);
  EXPECT_EQ(a->udpStats().own_frames_dropped, 0u);  // the kernel filter
  EXPECT_EQ(c->udpStats().own_frames_dropped, 0u);
  // Without the filter (a kernel that refused it) receive() drops and counts them.
  const int unused = 0;
  ASSERT_EQ(::setsockopt(a->pollFd(), SOL_SOCKET, SO_DETACH_FILTER, &unused, sizeof(unused)), 0) << std::strerror(errno);
  ASSERT_EQ(a->send(sentinel), kc::Status::kOk);
  ASSERT_EQ(c->send(sentinel), kc::Status::kOk);
  expectReceives(*a, sentinel);  // c's, after a's own one was dropped
  EXPECT_EQ(a->udpStats().own_frames_dropped, 1u);
  expectNothingPending(*a);
}

TEST(UdpBus, OneReceiveCallPerDatagramFromBatchedReads) {
  // More datagrams than one recvmmsg batch (16) are waiting: each comes out once, in order.
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  constexpr int kFrames = 40;
  for (int k = 0; k < kFrames; ++k) {
    const uint8_t payload[1] = {static_cast<uint8_t>(k)};
    ASSERT_EQ(a->send(kc::makeFrame(0x100 + k, 0, 1, payload)), kc::Status::kOk);
  }
  for (int k = 0; k < kFrames; ++k) {
    const uint8_t payload[1] = {static_cast<uint8_t>(k)};
    expectReceives(*b, kc::makeFrame(0x100 + k, 0, 1, payload));
  }
  expectNothingPending(*b);
  EXPECT_EQ(b->stats().frames_received, static_cast<uint64_t>(kFrames));
  EXPECT_EQ(b->udpStats().sequence_gaps, 0u);
}

TEST(UdpBus, InvalidFramesAreRejectedOnSendAndNeverReachTheBus) {
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  const std::vector<kiwi_can_frame_t> invalid = {
      kc::makeFrame(0x100, 0, 9),                                        // dlc 9
      kc::makeFrame(0x800, 0, 0),                                        // 12-bit id as standard frame
      kc::makeFrame(0x20000000, KIWI_CAN_FLAG_EXTENDED, 0),              // 30-bit id
      kc::makeFrame(0x100, 0x80, 0),                                     // unknown flag
      kc::makeFrame(0x40, KIWI_CAN_FLAG_ERROR | KIWI_CAN_FLAG_EXTENDED, 8),  // error + EXT
  };
  for (const auto& frame : invalid) {
    EXPECT_EQ(a->send(frame), kc::Status::kInvalidFrame) << kc::formatFrame(frame);
  }
  const auto sentinel = kc::makeFrame(0x001, 0, 0);
  ASSERT_EQ(a->send(sentinel), kc::Status::kOk);
  expectReceives(*b, sentinel);
  expectNothingPending(*b);
  EXPECT_EQ(a->stats().invalid_frames_rejected, invalid.size());
  EXPECT_EQ(a->stats().frames_sent, 1u);
  EXPECT_EQ(a->stats().send_errors, 0u);
}

TEST(UdpBus, SendBatchPutsEveryValidFrameOnTheBusInOrderAndRefusesTheInvalidOnes) {
  // 40 frames (more than one sendmmsg of 32), every 7th invalid: the others arrive in
  // order and each carries its own status, as 40 send() calls would.
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  constexpr int kFrames = 40;
  std::vector<kiwi_can_frame_t> frames;
  for (int k = 0; k < kFrames; ++k) {
    const uint8_t payload[2] = {static_cast<uint8_t>(k), 0xA5};
    frames.push_back(k % 7 == 3 ? kc::makeFrame(0x100 + k, 0, 9) : kc::makeFrame(0x100 + k, 0, 2, payload));
  }
  std::vector<kc::Status> statuses(kFrames, kc::Status::kError);
  const int invalid = 6;  // k = 3, 10, 17, 24, 31, 38
  EXPECT_EQ(a->sendBatch(frames.data(), kFrames, statuses.data()), kFrames - invalid);
  for (int k = 0; k < kFrames; ++k) {
    EXPECT_EQ(statuses[k], k % 7 == 3 ? kc::Status::kInvalidFrame : kc::Status::kOk) << k;
    if (k % 7 != 3) expectReceives(*b, frames[k]);
  }
  expectNothingPending(*b);
  EXPECT_EQ(a->stats().frames_sent, static_cast<uint64_t>(kFrames - invalid));
  EXPECT_EQ(a->stats().invalid_frames_rejected, static_cast<uint64_t>(invalid));
  EXPECT_EQ(a->stats().send_errors, 0u);
  EXPECT_EQ(b->udpStats().sequence_gaps, 0u);  // one sequence number per frame sent, none skipped
  EXPECT_EQ(b->stats().frames_received, static_cast<uint64_t>(kFrames - invalid));
  // An empty batch sends nothing.
  EXPECT_EQ(a->sendBatch(frames.data(), 0, statuses.data()), 0);
  EXPECT_EQ(a->stats().frames_sent, static_cast<uint64_t>(kFrames - invalid));
}

TEST(UdpBus, ReceiveBatchHandsOutWhatIsThereInOrder) {
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  for (int k = 0; k < 5; ++k) ASSERT_EQ(a->send(kc::makeFrame(0x180 + k, 0, 0)), kc::Status::kOk);
  const auto sentinel = kc::makeFrame(0x7AB, 0, 0);
  ASSERT_EQ(a->send(sentinel), kc::Status::kOk);
  expectReceives(*b, kc::makeFrame(0x180, 0, 0));  // waits until the datagrams are there
  kiwi_can_frame_t got[8];
  const int n = b->receiveBatch(got, 3);
  ASSERT_EQ(n, 3);  // capped at the capacity
  for (int k = 0; k < 3; ++k) EXPECT_EQ(got[k].id, 0x181u + k);
  // The rest: 0x184 and the sentinel. (They are queued on the socket by now: the first
  // batch came after the first frame, and all six were sent before it.)
  int rest = 0;
  for (int tries = 0; tries < 1000 && rest < 2; ++tries) rest += b->receiveBatch(got + rest, 8 - rest);
  ASSERT_EQ(rest, 2);
  EXPECT_EQ(got[0].id, 0x184u);
  EXPECT_EQ(got[1].id, sentinel.id);
  EXPECT_EQ(b->receiveBatch(got, 8), 0);  // nothing left: no wait
}

TEST(UdpBus, MalformedDatagramsAreCountedAndDropped) {
  const std::string url = uniqueBusUrl();
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(b);
  RawBusWriter writer(url);

  kc::udp_wire::Datagram datagram;
  datagram.sender_id = 0x1234;
  datagram.frame = kc::makeFrame(0x100, 0, 2);
  uint8_t good[kc::udp_wire::kDatagramSize];
  kc::udp_wire::encode(datagram, good);
  auto sendMutated = [&](std::size_t offset, uint8_t value) {
    uint8_t copy[kc::udp_wire::kDatagramSize];
    std::memcpy(copy, good, sizeof(copy));
    copy[offset] = value;
    writer.write(copy, sizeof(copy));
  };
  writer.write(good, 0);                    // empty
  writer.write(good, 31);                   // short
  uint8_t long_datagram[64] = {};
  std::memcpy(long_datagram, good, sizeof(good));
  writer.write(long_datagram, sizeof(long_datagram));  // long, valid prefix
  sendMutated(0, 'k');                      // magic
  sendMutated(4, 0);                        // version
  sendMutated(7, 0xFF);                     // reserved
  sendMutated(6, 200);                      // dlc
  sendMutated(21, 0x08);                    // 11-bit id 0x800
  sendMutated(23, 0x20);                    // id 0x20000100, beyond 29 bits
  sendMutated(5, 0x40);                     // unknown flag
  const std::size_t malformed_count = 10;

  const auto sentinel = kc::makeFrame(0x3FF, 0, 1);
  writer.writeDatagram(0x99, 0, sentinel);
  expectReceives(*b, sentinel);
  expectNothingPending(*b);
  const kc::TransportStats stats = b->stats();
  EXPECT_EQ(stats.malformed_dropped, malformed_count);
  EXPECT_EQ(stats.frames_received, 1u);
  EXPECT_EQ(stats.receive_errors, 0u);
}

TEST(UdpBus, SequenceGapsFromOneSenderAreCounted) {
  const std::string url = uniqueBusUrl();
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(b);
  RawBusWriter writer(url);
  const auto frame = kc::makeFrame(0x10, 0, 0);
  for (uint32_t sequence : {7u, 8u, 12u, 13u}) writer.writeDatagram(0xABCDEF, sequence, frame);
  writer.writeDatagram(0x777, 100, frame);  // another sender: its own baseline
  for (int i = 0; i < 5; ++i) expectReceives(*b, frame);
  EXPECT_EQ(b->udpStats().sequence_gaps, 3u);  // 9, 10, 11
}

TEST(UdpBus, ReceiveTimesOutWithinBounds) {
  auto a = kiwi_test::openUdpBusOrFail(uniqueBusUrl());
  ASSERT_TRUE(a);
  kiwi_can_frame_t frame{};
  EXPECT_EQ(a->receive(frame, microseconds(0)), kc::Status::kWouldBlock);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(a->receive(frame, microseconds(20000)), kc::Status::kTimeout);
  const auto elapsed_us = std::chrono::duration_cast<microseconds>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(elapsed_us, 20000);
  EXPECT_LT(elapsed_us, 1000000);
}

TEST(UdpBus, PollFdBecomesReadableWhenAFrameArrives) {
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  pollfd descriptor{b->pollFd(), POLLIN, 0};
  EXPECT_EQ(::poll(&descriptor, 1, 0), 0);
  ASSERT_EQ(a->send(kc::makeFrame(0x42, 0, 0)), kc::Status::kOk);
  EXPECT_EQ(::poll(&descriptor, 1, 2000), 1);
  EXPECT_TRUE(descriptor.revents & POLLIN);
}

TEST(UdpBus, FramesCrossProcesses) {
  const std::string url = uniqueBusUrl();
  auto parent = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(parent);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // Child: join, announce readiness, answer each request with id + 1, then leave.
    std::string error;
    auto endpoint = kc::UdpBusTransport::open(url, &error);
    if (!endpoint) ::_exit(10);
    if (endpoint->send(kc::makeFrame(0x700, 0, 0)) != kc::Status::kOk) ::_exit(11);
    for (int i = 0; i < 3; ++i) {
      kiwi_can_frame_t request{};
      if (endpoint->receive(request, kArrivalTimeout_us) != kc::Status::kOk) ::_exit(12);
      request.id += 1;
      if (endpoint->send(request) != kc::Status::kOk) ::_exit(13);
    }
    ::_exit(0);
  }
  expectReceives(*parent, kc::makeFrame(0x700, 0, 0));
  for (uint8_t i = 0; i < 3; ++i) {
    const uint8_t payload[1] = {i};
    ASSERT_EQ(parent->send(kc::makeFrame(0x100 + 2 * i, 0, 1, payload)), kc::Status::kOk);
    expectReceives(*parent, kc::makeFrame(0x101 + 2 * i, 0, 1, payload));
  }
  int child_status = 0;
  ASSERT_EQ(::waitpid(child, &child_status, 0), child);
  EXPECT_TRUE(WIFEXITED(child_status));
  EXPECT_EQ(WEXITSTATUS(child_status), 0);
}

TEST(UdpBus, RoundTripLatency) {
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  constexpr int kRoundTrips = 2000;
  std::vector<long> round_trip_us;
  round_trip_us.reserve(kRoundTrips);
  kiwi_can_frame_t frame = kc::makeFrame(0x181, 0, 8);
  for (int i = 0; i < kRoundTrips; ++i) {
    const auto start = std::chrono::steady_clock::now();
    ASSERT_EQ(a->send(frame), kc::Status::kOk);
    kiwi_can_frame_t echoed{};
    ASSERT_EQ(b->receive(echoed, kArrivalTimeout_us), kc::Status::kOk);
    ASSERT_EQ(b->send(echoed), kc::Status::kOk);
    ASSERT_EQ(a->receive(echoed, kArrivalTimeout_us), kc::Status::kOk);
    round_trip_us.push_back(
        std::chrono::duration_cast<microseconds>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(round_trip_us.begin(), round_trip_us.end());
  const long median_us = round_trip_us[kRoundTrips / 2];
  const long p99_us = round_trip_us[kRoundTrips * 99 / 100];
  const long max_us = round_trip_us.back();
  std::printf("udp bus round trip over %d frames: median %ld us, p99 %ld us, max %ld us\n", kRoundTrips, median_us,
              p99_us, max_us);
  RecordProperty("round_trip_median_us", std::to_string(median_us));
  RecordProperty("round_trip_p99_us", std::to_string(p99_us));
  EXPECT_LT(median_us, 5000);  // loose: a loaded 2-core CI box, not a benchmark gate
  EXPECT_EQ(a->udpStats().sequence_gaps + b->udpStats().sequence_gaps, 0u);
}

// The UDP bus with ?bitrate=: frames from several endpoints contend by identifier and are
// delivered at their wire end time; pollFd is not readable while a frame is held; an
// overloaded bus delays more and more and drops what no longer fits the queue.
#include <poll.h>
#include <sys/random.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"
#include "support/unique_bus.hpp"
#include "kiwi_controller/can/wire_model.h"

namespace kc = kiwi_controller::can;
using std::chrono::microseconds;

namespace {

using kiwi_test::uniqueBusUrl;

const uint8_t kBytes[8] = {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88};
// An 8-byte standard frame at 125 kbit/s: 135 bits (worst-case stuffing) of 8 us.
constexpr int64_t kFrameAt125kNs = 1080000;
// Upper bounds on delivery, generous for a loaded 2-core VM: the model's time plus this.
constexpr int64_t kSlackNs = 200000000;  // 200 ms
constexpr microseconds kArrivalTimeout_us{2000000};
constexpr int kAttempts = 10;

struct Delivered {
  uint32_t id;
  int64_t at_ns;
};

}  // namespace

// A blocker from A takes the bus; while it is on the wire A queues 0x110, 0x330, 0x050 and
// B 0x120, 0x130, 0x310. The third endpoint C gets the blocker, then the senders' next
// frames by identifier, each sender's in its order (A's 0x050 waits behind its 0x330),
// each no earlier than the blocker's offer plus (its place + 1) wire times. The burst must
// be sent within the blocker's 1.08 ms for that order to be the bus's; an attempt whose
// sending took longer (a VM stall) is repeated on a fresh bus, up to kAttempts.
TEST(UdpBusBitrate, BurstFromTwoEndpointsArrivesInArbitrationOrderAtWireTime) {
  const std::vector<uint32_t> expected = {0x7F0, 0x110, 0x120, 0x130, 0x310, 0x330, 0x050};
  bool valid_attempt = false;
  for (int attempt = 0; attempt < kAttempts && !valid_attempt; ++attempt) {
    const std::string url = uniqueBusUrl("?bitrate=125000");
    auto a = kiwi_test::openUdpBusOrFail(url);
    auto b = kiwi_test::openUdpBusOrFail(url);
    auto c = kiwi_test::openUdpBusOrFail(url);
    ASSERT_TRUE(a && b && c);

    const int64_t blocker_sent_ns = kiwi_test::monotonicNs();
    ASSERT_EQ(a->send(kc::makeFrame(0x7F0, 0, 8, kBytes)), kc::Status::kOk);
    for (uint32_t id : {0x110u, 0x330u, 0x050u}) ASSERT_EQ(a->send(kc::makeFrame(id, 0, 8, kBytes)), kc::Status::kOk);
    for (uint32_t id : {0x120u, 0x130u, 0x310u}) ASSERT_EQ(b->send(kc::makeFrame(id, 0, 8, kBytes)), kc::Status::kOk);
    const int64_t burst_sent_ns = kiwi_test::monotonicNs();
    if (burst_sent_ns - blocker_sent_ns > kFrameAt125kNs / 2) continue;  // not the premise: try again
    valid_attempt = true;

    std::vector<Delivered> delivered;
    kiwi_can_frame_t frame{};
    while (delivered.size() < expected.size()) {
      ASSERT_EQ(c->receive(frame, kArrivalTimeout_us), kc::Status::kOk) << "after " << delivered.size() << " frames";
      delivered.push_back({frame.id, kiwi_test::monotonicNs()});
    }
    EXPECT_EQ(c->receive(frame, microseconds(20000)), kc::Status::kTimeout) << "exactly seven frames";
    for (std::size_t k = 0; k < expected.size(); ++k) {
      EXPECT_EQ(delivered[k].id, expected[k]) << "place " << k;
      const int64_t model_ns = static_cast<int64_t>(k + 1) * kFrameAt125kNs;
      EXPECT_GE(delivered[k].at_ns - blocker_sent_ns, model_ns) << "place " << k << " came before its wire time";
      EXPECT_LE(delivered[k].at_ns - burst_sent_ns, model_ns + kSlackNs) << "place " << k;
    }
    // B sees A's four frames, each held for the wire too; its own three are dropped.
    int b_got = 0;
    while (b_got < 4 && b->receive(frame, kArrivalTimeout_us) == kc::Status::kOk) ++b_got;
    EXPECT_EQ(b_got, 4);
    EXPECT_EQ(b->receive(frame, microseconds(20000)), kc::Status::kTimeout);
    EXPECT_EQ(b->udpStats().own_frames_dropped, 3u);
    EXPECT_EQ(b->udpStats().wire_frames_offered, 7u);
    EXPECT_EQ(a->receive(frame, kArrivalTimeout_us), kc::Status::kOk) << "A gets B's frames";
    EXPECT_EQ(c->stats().receive_overflow_dropped, 0u);
  }
  EXPECT_TRUE(valid_attempt) << "in " << kAttempts << " attempts the burst never went out within half a frame time";
}

// pollFd: readable when the held frame becomes due, not while it waits and not after it
// was read. At 10 kbit/s an 8-byte frame takes 13.5 ms.
TEST(UdpBusBitrate, PollFdIsReadableOnlyWhenAHeldFrameIsDue) {
  constexpr int64_t kFrameAt10kNs = 13500000;
  bool valid_attempt = false;
  for (int attempt = 0; attempt < kAttempts && !valid_attempt; ++attempt) {
    const std::string url = uniqueBusUrl("?bitrate=10000");
    auto a = kiwi_test::openUdpBusOrFail(url);
    auto b = kiwi_test::openUdpBusOrFail(url);
    ASSERT_TRUE(a && b);
    pollfd descriptor{b->pollFd(), POLLIN, 0};
    EXPECT_NE(b->pollFd(), -1);
    EXPECT_EQ(::poll(&descriptor, 1, 0), 0);
    const int64_t sent_ns = kiwi_test::monotonicNs();
    ASSERT_EQ(a->send(kc::makeFrame(0x42, 0, 8, kBytes)), kc::Status::kOk);
    // Wait for the datagram itself to reach B (the socket makes the fd readable).
    ASSERT_EQ(::poll(&descriptor, 1, 2000), 1);
    kiwi_can_frame_t frame{};
    const kc::Status early = b->receive(frame, microseconds(0));
    const bool still_held = ::poll(&descriptor, 1, 0) == 0;
    if (kiwi_test::monotonicNs() - sent_ns > kFrameAt10kNs / 2) continue;  // a stall: the premise does not hold
    valid_attempt = true;
    EXPECT_EQ(early, kc::Status::kWouldBlock) << "held for its wire time";
    EXPECT_TRUE(still_held) << "pollFd must not report readable for a held frame";
    ASSERT_EQ(::poll(&descriptor, 1, 2000), 1) << "readable once due";
    EXPECT_GE(kiwi_test::monotonicNs() - sent_ns, kFrameAt10kNs);
    ASSERT_EQ(b->receive(frame, microseconds(0)), kc::Status::kOk);
    EXPECT_EQ(frame.id, 0x42u);
    EXPECT_EQ(::poll(&descriptor, 1, 0), 0) << "nothing left";
    EXPECT_EQ(b->receive(frame, microseconds(0)), kc::Status::kWouldBlock);
  }
  EXPECT_TRUE(valid_attempt) << "in " << kAttempts << " attempts the check never ran within half a frame time";
}

// 400 frames offered at once to a 125 kbit/s bus: the k-th delivered one comes no earlier
// than (k + 1) frame times after the burst began (the queueing delay grows by 1.08 ms a
// frame), and what does not fit the receiver's 256-frame queue is dropped and counted.
// Sent in chunks of 40, each once the receiver has read the last into its model, so the
// socket's own buffer never overflows (that would be a sequence gap, not the model's drop).
TEST(UdpBusBitrate, OverloadedBusDelaysGrowAndOverflowIsCounted) {
  constexpr int kFrames = 400;
  const std::string url = uniqueBusUrl("?bitrate=125000");
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto c = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && c);
  std::vector<Delivered> delivered;
  delivered.reserve(kFrames);
  std::atomic<bool> ready{false};
  std::thread receiver([&] {
    kiwi_can_frame_t frame{};
    ready = true;
    while (c->receive(frame, kArrivalTimeout_us) == kc::Status::kOk) delivered.push_back({frame.id, kiwi_test::monotonicNs()});
  });
  while (!ready) std::this_thread::yield();
  const int64_t burst_start_ns = kiwi_test::monotonicNs();
  int sent = 0;
  for (int k = 0; k < kFrames; ++k) {
    if (a->send(kc::makeFrame(0x100 + (k % 0x600), 0, 8, kBytes)) == kc::Status::kOk) ++sent;
    if ((k + 1) % 40 != 0) continue;
    const int64_t give_up_ns = kiwi_test::monotonicNs() + kSlackNs * 10;
    while (c->udpStats().wire_frames_offered < static_cast<uint64_t>(sent) && kiwi_test::monotonicNs() < give_up_ns)
      std::this_thread::yield();
  }
  const int64_t burst_end_ns = kiwi_test::monotonicNs();
  receiver.join();
  EXPECT_EQ(sent, kFrames);
  const kc::UdpBusStats udp = c->udpStats();
  const kc::TransportStats stats = c->stats();
  EXPECT_GT(udp.wire_overflow_dropped, 0u) << "400 frames at once do not fit 256";
  EXPECT_EQ(stats.receive_overflow_dropped, udp.wire_overflow_dropped);
  EXPECT_EQ(udp.sequence_gaps, 0u);
  EXPECT_EQ(udp.wire_frames_offered, static_cast<uint64_t>(kFrames));
  EXPECT_EQ(delivered.size() + udp.wire_overflow_dropped, static_cast<uint64_t>(kFrames));
  // The queue holds 256; a few more fit as frames leave the wire while the burst is sent.
  const uint64_t left_during_burst = static_cast<uint64_t>((burst_end_ns - burst_start_ns) / kFrameAt125kNs) + 1;
  EXPECT_GE(delivered.size(), 256u);
  EXPECT_LE(delivered.size(), 256u + left_during_burst);
  for (std::size_t k = 0; k < delivered.size(); ++k) {
    const int64_t model_ns = static_cast<int64_t>(k + 1) * kFrameAt125kNs;
    ASSERT_GE(delivered[k].at_ns - burst_start_ns, model_ns) << "frame " << k << " before its queueing delay";
  }
  const int64_t last_ns = delivered.back().at_ns - burst_start_ns;
  EXPECT_LE(last_ns, static_cast<int64_t>(delivered.size()) * kFrameAt125kNs + (burst_end_ns - burst_start_ns) + kSlackNs);
}

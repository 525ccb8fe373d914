// The wire model (can/wire_model.h) by hand: frame lengths, arbitration by identifier,
// a busy bus, an overloaded bus's linearly growing delay, the fixed queue's overflow.
#include <gtest/gtest.h>

#include <cstdint>

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/wire_model.h"

namespace kc = kiwi_controller::can;

namespace {

const uint8_t kBytes[8] = {1, 2, 3, 4, 5, 6, 7, 8};

kiwi_can_frame_t standard8(uint32_t id) { return kc::makeFrame(id, 0, 8, kBytes); }

// 135 bits (47 + 64 + ⌊97/4⌋) at 1 Mbit/s.
constexpr int64_t kStandard8WorstNs = 135000;

kc::WireEntry popOrFail(kc::WireBus& bus, int64_t now_ns) {
  kc::WireEntry entry;
  EXPECT_TRUE(kc::wirePopDue(bus, now_ns, &entry)) << "nothing due at " << now_ns << " ns";
  return entry;
}

}  // namespace

TEST(WireModel, FrameBitsStandardExtendedRemote) {
  EXPECT_EQ(kc::classicFrameBits(0, false, false), 47);
  EXPECT_EQ(kc::classicFrameBits(8, false, false), 111);
  EXPECT_EQ(kc::classicFrameBits(0, false, true), 55);    // + ⌊33/4⌋
  EXPECT_EQ(kc::classicFrameBits(8, false, true), 135);   // + ⌊97/4⌋
  EXPECT_EQ(kc::classicFrameBits(0, true, false), 67);
  EXPECT_EQ(kc::classicFrameBits(8, true, false), 131);
  EXPECT_EQ(kc::classicFrameBits(0, true, true), 80);     // + ⌊53/4⌋
  EXPECT_EQ(kc::classicFrameBits(8, true, true), 160);    // + ⌊117/4⌋
  EXPECT_EQ(kc::classicFrameBits(12, true, true), 160) << "a classical frame carries at most 8 bytes";
  // A remote request asking for 8 bytes carries none.
  EXPECT_EQ(kc::frameWireBits(kc::makeFrame(0x123, KIWI_CAN_FLAG_RTR, 8), true), 55);
  EXPECT_EQ(kc::frameWireBits(kc::makeFrame(0x123, KIWI_CAN_FLAG_EXTENDED, 8, kBytes), true), 160);
  EXPECT_EQ(kc::wireTimeNs(135, 125000.0), 1080000);
  EXPECT_EQ(kc::wireTimeNs(135, 1e6), 135000);
}

TEST(WireModel, ArbitrationFieldOrder) {
  // Standard before extended with the same base id; data before remote with the same id.
  const uint32_t standard = kc::arbitrationKey(kc::makeFrame(0x123, 0, 0));
  const uint32_t standard_rtr = kc::arbitrationKey(kc::makeFrame(0x123, KIWI_CAN_FLAG_RTR, 0));
  const uint32_t extended = kc::arbitrationKey(kc::makeFrame(0x123u << 18, KIWI_CAN_FLAG_EXTENDED, 0));
  const uint32_t extended_rtr =
      kc::arbitrationKey(kc::makeFrame(0x123u << 18, KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR, 0));
  const uint32_t lower_base_extended = kc::arbitrationKey(kc::makeFrame(0x122u << 18 | 0x3FFFF, KIWI_CAN_FLAG_EXTENDED, 0));
  EXPECT_LT(standard, standard_rtr);
  EXPECT_LT(standard_rtr, extended);
  EXPECT_LT(extended, extended_rtr);
  EXPECT_LT(lower_base_extended, standard) << "the base id is compared first";
}

TEST(WireModel, OneFrameEndsAfterItsBitCount) {
  kc::WireBus bus = kc::makeWireBus(1e6, true);
  ASSERT_TRUE(kc::wireOffer(bus, standard8(0x181), 0, 1));
  EXPECT_EQ(kc::wireNextEventNs(bus), 0) << "an idle bus arbitrates at the offer";
  kc::wireAdvance(bus, 0);
  EXPECT_EQ(kc::wireNextEventNs(bus), kStandard8WorstNs);
  kc::WireEntry entry;
  EXPECT_FALSE(kc::wirePopDue(bus, kStandard8WorstNs - 1, &entry)) << "held until its last bit";
  entry = popOrFail(bus, kStandard8WorstNs);
  EXPECT_EQ(entry.frame.id, 0x181u);
  EXPECT_EQ(entry.start_ns, 0);
  EXPECT_EQ(entry.end_ns, 135000);
  EXPECT_EQ(kc::wireNextEventNs(bus), INT64_MAX);

  kc::WireBus nominal = kc::makeWireBus(1e6, false);
  kc::wireOffer(nominal, standard8(0x181), 0, 1);
  kc::wireAdvance(nominal, 0);
  EXPECT_EQ(popOrFail(nominal, INT64_MAX).end_ns, 111000) << "without stuff bits: 111 bits";
}

TEST(WireModel, TwoFramesAtOnceLowerIdFirst) {
  kc::WireBus bus = kc::makeWireBus(1e6, true);
  kc::wireOffer(bus, standard8(0x200), 1000, 1);  // offered first, loses arbitration
  kc::wireOffer(bus, standard8(0x100), 1000, 2);
  kc::wireAdvance(bus, 1000);
  EXPECT_EQ(kc::wireQueued(bus), 2u);
  EXPECT_EQ(kc::wireNextEventNs(bus), 136000) << "the winner's end; the loser's arbitration is not yet committed";
  const kc::WireEntry first = popOrFail(bus, INT64_MAX);
  kc::wireAdvance(bus, INT64_MAX);
  const kc::WireEntry second = popOrFail(bus, INT64_MAX);
  EXPECT_EQ(first.frame.id, 0x100u);
  EXPECT_EQ(first.end_ns, 1000 + 135000);
  EXPECT_EQ(second.frame.id, 0x200u);
  EXPECT_EQ(second.start_ns, 136000);
  EXPECT_EQ(second.end_ns, 1000 + 270000) << "the second ends after both wire times";

  // Standard beats extended with the same base id.
  kc::WireBus mixed = kc::makeWireBus(1e6, true);
  kc::wireOffer(mixed, kc::makeFrame(0x123u << 18, KIWI_CAN_FLAG_EXTENDED, 8, kBytes), 0, 1);
  kc::wireOffer(mixed, standard8(0x123), 0, 2);
  kc::wireAdvance(mixed, INT64_MAX);
  EXPECT_EQ(popOrFail(mixed, INT64_MAX).frame.flags, 0);
  EXPECT_EQ(popOrFail(mixed, INT64_MAX).end_ns, 135000 + 160000);
}

TEST(WireModel, FrameOfferedWhileBusyWaits) {
  kc::WireBus bus = kc::makeWireBus(1e6, true);
  kc::wireOffer(bus, standard8(0x300), 0, 1);
  kc::wireAdvance(bus, 10000);
  // A lower id arriving mid-frame does not preempt: it waits for the bus to be idle,
  // and then beats the other waiting frame offered earlier.
  kc::wireOffer(bus, standard8(0x050), 50000, 2);
  kc::wireOffer(bus, standard8(0x010), 130000, 3);
  kc::wireAdvance(bus, 130000);
  EXPECT_EQ(kc::wireNextEventNs(bus), 135000);
  kc::wireAdvance(bus, INT64_MAX);
  const kc::WireEntry a = popOrFail(bus, INT64_MAX);
  const kc::WireEntry b = popOrFail(bus, INT64_MAX);
  const kc::WireEntry c = popOrFail(bus, INT64_MAX);
  EXPECT_EQ(a.frame.id, 0x300u);
  EXPECT_EQ(a.end_ns, 135000);
  EXPECT_EQ(b.frame.id, 0x010u);
  EXPECT_EQ(b.start_ns, 135000);
  EXPECT_EQ(b.end_ns, 270000);
  EXPECT_EQ(c.frame.id, 0x050u);
  EXPECT_EQ(c.end_ns, 405000);
  EXPECT_EQ(c.end_ns - c.offered_ns, 355000) << "waited 220 us, then its own 135 us";
}

TEST(WireModel, EachSenderInOrderTheirNextFramesContend) {
  // Sender 1 queues 0x110, 0x330, 0x050 behind its blocker, sender 2 0x120, 0x130, 0x310:
  // the heads contend by id, each sender's frames leave in its order (0x050 last).
  kc::WireBus bus = kc::makeWireBus(125000.0, true);
  kc::wireOffer(bus, standard8(0x7F0), 0, 1);
  for (uint32_t id : {0x110u, 0x330u, 0x050u}) kc::wireOffer(bus, standard8(id), 1000, 1);
  for (uint32_t id : {0x120u, 0x130u, 0x310u}) kc::wireOffer(bus, standard8(id), 2000, 2);
  kc::wireAdvance(bus, INT64_MAX);
  const uint32_t expected[] = {0x7F0, 0x110, 0x120, 0x130, 0x310, 0x330, 0x050};
  for (int k = 0; k < 7; ++k) {
    const kc::WireEntry entry = popOrFail(bus, INT64_MAX);
    EXPECT_EQ(entry.frame.id, expected[k]) << "place " << k;
    EXPECT_EQ(entry.end_ns, (k + 1) * 1080000) << "place " << k;
  }
  // One sender alone: strictly its order, whatever the ids.
  kc::WireBus one = kc::makeWireBus(1e6, true);
  for (uint32_t id : {0x300u, 0x200u, 0x100u}) kc::wireOffer(one, standard8(id), 0, 7);
  kc::wireAdvance(one, INT64_MAX);
  for (uint32_t id : {0x300u, 0x200u, 0x100u}) EXPECT_EQ(popOrFail(one, INT64_MAX).frame.id, id);
}

TEST(WireModel, OverloadDelayGrowsLinearly) {
  // One 135 us frame offered every 112.5 us: 120 % load. Frame k is offered at k·P, starts
  // at k·W, ends at (k + 1)·W: its delay W + k·(W − P) grows by 22.5 us per frame.
  constexpr int64_t kPeriodNs = 112500;
  constexpr int kFrames = 40;
  kc::WireBus bus = kc::makeWireBus(1e6, true);
  int64_t previous_delay_ns = 0;
  int popped = 0;
  for (int k = 0; k < kFrames; ++k) {
    const int64_t now_ns = k * kPeriodNs;
    ASSERT_TRUE(kc::wireOffer(bus, standard8(0x181), now_ns, 1));
    kc::wireAdvance(bus, now_ns);
    kc::WireEntry entry;
    while (kc::wirePopDue(bus, now_ns, &entry)) ++popped;
  }
  kc::wireAdvance(bus, INT64_MAX);
  kc::WireEntry entry;
  while (kc::wirePopDue(bus, INT64_MAX, &entry)) {
    const int k = static_cast<int>(entry.offered_ns / kPeriodNs);
    ASSERT_EQ(entry.offered_ns, k * kPeriodNs);
    EXPECT_EQ(entry.end_ns, (k + 1) * kStandard8WorstNs);
    const int64_t delay_ns = entry.end_ns - entry.offered_ns;
    EXPECT_EQ(delay_ns, kStandard8WorstNs + k * 22500) << "frame " << k;
    if (k > popped) {
      EXPECT_EQ(delay_ns - previous_delay_ns, 22500);
    }
    previous_delay_ns = delay_ns;
  }
  EXPECT_EQ(previous_delay_ns, 135000 + 39 * 22500) << "the last frame waited 877.5 us";
  // 40 offers over 4.3875 ms; 32 finished by the last offer (32 · 135 us = 4.32 ms).
  EXPECT_EQ(popped, 32);

  // At 60 % load (every 225 us) no frame waits: every delay is the wire time.
  kc::WireBus light = kc::makeWireBus(1e6, true);
  for (int k = 0; k < kFrames; ++k) {
    kc::wireOffer(light, standard8(0x181), k * 225000, 1);
    kc::wireAdvance(light, k * 225000);
  }
  kc::wireAdvance(light, INT64_MAX);
  int light_popped = 0;
  while (kc::wirePopDue(light, INT64_MAX, &entry)) {
    EXPECT_EQ(entry.end_ns - entry.offered_ns, kStandard8WorstNs);
    ++light_popped;
  }
  EXPECT_EQ(light_popped, kFrames);
}

TEST(WireModel, QueueOverflowIsCounted) {
  kc::WireBus bus = kc::makeWireBus(1e6, true);
  for (std::size_t k = 0; k < kc::WireBus::kCapacity; ++k)
    ASSERT_TRUE(kc::wireOffer(bus, standard8(static_cast<uint32_t>(0x7FF - k)), 0, k + 1)) << k;  // 256 senders
  EXPECT_FALSE(kc::wireOffer(bus, standard8(0x001), 0, 1000));
  EXPECT_EQ(bus.overflow_dropped, 1u);
  EXPECT_EQ(bus.frames_offered, 257u);
  EXPECT_EQ(kc::wireQueued(bus), 256u);
  kc::wireAdvance(bus, INT64_MAX);
  kc::WireEntry entry;
  uint32_t previous_id = 0;
  int popped = 0;
  while (kc::wirePopDue(bus, INT64_MAX, &entry)) {
    EXPECT_GT(entry.frame.id, previous_id) << "identifier order";
    previous_id = entry.frame.id;
    ++popped;
  }
  EXPECT_EQ(popped, 256);
  EXPECT_EQ(entry.end_ns, 256 * kStandard8WorstNs);
  EXPECT_EQ(previous_id, 0x7FFu);
  // Room again: the same offer is accepted.
  EXPECT_TRUE(kc::wireOffer(bus, standard8(0x001), 0, 1000));
  EXPECT_EQ(bus.overflow_dropped, 1u);
}

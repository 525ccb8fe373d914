// FdFramingTransport (can/fd_framing_transport.h): classical frames out as CAN FD frames with
// BRS and back, on the in-process bus and the UDP bus; remote frames and FD frames longer than
// 8 bytes counted and skipped; a classical transport refused with its reason; the frames'
// wire times the FD ones (8 data bytes at 1 Mbit/s, data phase 4 Mbit/s: 33 nominal bits +
// 114 data bits = 61.5 us, against 135 us classical); no allocation per frame.
#include <gtest/gtest.h>

#include <time.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "kiwi_controller/can/fd_framing_transport.h"
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"
#include "kiwi_controller/can/wire_model.h"
#include "support/count_allocations.hpp"
#include "support/unique_bus.hpp"

namespace kc = kiwi_controller::can;
using std::chrono::microseconds;

namespace {

constexpr microseconds kArrivalTimeout_us{2000000};

std::unique_ptr<kc::FdFramingTransport> framed(std::unique_ptr<kc::Transport> inner) {
  std::string error;
  auto transport = kc::FdFramingTransport::wrap(std::move(inner), &error);
  EXPECT_NE(transport, nullptr) << error;
  return transport;
}

std::unique_ptr<kc::Transport> udpOrFail(const std::string& url) {
  std::string error;
  auto transport = kc::openTransport(url, &error);
  EXPECT_NE(transport, nullptr) << error;
  return transport;
}

kiwi_can_frame_t classic(uint32_t id, uint8_t flags, uint8_t dlc, uint8_t seed = 0x30) {
  uint8_t bytes[8];
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<uint8_t>(seed + 11 * i);
  return kc::makeFrame(id, flags, dlc, bytes);
}

// Lengths 0..8, standard and extended: out as FD + BRS (seen raw), back as the same classical frame.
void expectRoundTrip(kc::Transport& sender, kc::Transport& raw, kc::Transport& receiver,
                     const std::function<void()>& step, microseconds timeout) {
  for (uint8_t length = 0; length <= 8; ++length) {
    for (const auto& [id, flags] : {std::pair<uint32_t, uint8_t>{0x181u + length, 0},
                                    std::pair<uint32_t, uint8_t>{0x18FF0000u + length, KIWI_CAN_FLAG_EXTENDED}}) {
      const kiwi_can_frame_t sent = classic(id, flags, length);
      ASSERT_EQ(sender.send(sent), kc::Status::kOk) << kc::formatFrame(sent);
      step();
      kc::CanFdFrame on_wire;
      ASSERT_EQ(raw.receiveFd(on_wire, timeout), kc::Status::kOk) << kc::formatFrame(sent);
      EXPECT_EQ(on_wire.flags, flags | kc::kFdFlagFd | kc::kFdFlagBrs) << kc::formatFdFrame(on_wire);
      EXPECT_EQ(on_wire.length, length);
      EXPECT_EQ(on_wire.id, id);
      kiwi_can_frame_t got{};
      ASSERT_EQ(receiver.receive(got, timeout), kc::Status::kOk) << kc::formatFrame(sent);
      EXPECT_TRUE(kc::framesEqual(got, sent)) << kc::formatFrame(got) << " vs " << kc::formatFrame(sent);
    }
  }
}

}  // namespace

TEST(FdFraming, RoundTripOnTheInProcessBus) {
  kc::InProcessBus bus;
  auto a = framed(bus.connect());
  auto b = framed(bus.connect());
  auto raw = bus.connect();
  auto classic_reader = bus.connect();
  ASSERT_TRUE(a && b);
  expectRoundTrip(*a, *raw, *b, [] {}, microseconds(0));
  EXPECT_EQ(a->fdFramingStats().fd_frames_sent, 18u);
  EXPECT_EQ(b->fdFramingStats().fd_frames_received, 18u);
  EXPECT_EQ(b->fdFramingStats().classical_frames_received, 0u);
  EXPECT_EQ(a->stats().frames_sent, 18u);
  EXPECT_EQ(b->stats().frames_received, 18u);
  EXPECT_TRUE(a->carriesFd());
  kiwi_can_frame_t nothing{};
  EXPECT_EQ(classic_reader->receive(nothing, microseconds(0)), kc::Status::kWouldBlock)
      << "a classical reader sees none of them";
  EXPECT_EQ(classic_reader->stats().fd_frames_skipped, 18u);
}

TEST(FdFraming, RoundTripOnTheUdpBus) {
  const std::string url = kiwi_test::uniqueBusUrl("?bitrate=1000000&dbitrate=4000000");
  auto a = framed(udpOrFail(url));
  auto b = framed(udpOrFail(url));
  auto raw = udpOrFail(url);
  ASSERT_TRUE(a && b && raw);
  expectRoundTrip(*a, *raw, *b, [] {}, kArrivalTimeout_us);
  EXPECT_EQ(b->fdFramingStats().fd_frames_received, 18u);
  EXPECT_EQ(a->describe(), a->inner().describe() + ", classical frames as CAN FD (BRS)");
}

// Remote frames (none in CAN FD) are not sent; FD frames above 8 bytes are skipped on receive;
// classical frames from a classical node pass as they are; invalid frames are refused.
TEST(FdFraming, RemoteLongAndClassicalFrames) {
  kc::InProcessBus bus;
  auto a = framed(bus.connect());
  auto raw = bus.connect();
  ASSERT_TRUE(a);
  EXPECT_EQ(a->send(kc::makeFrame(0x701, KIWI_CAN_FLAG_RTR, 1)), kc::Status::kNotSupported);
  EXPECT_EQ(a->send(classic(0x181, 0, 9)), kc::Status::kInvalidFrame);
  kc::CanFdFrame nothing_fd;
  EXPECT_EQ(raw->receiveFd(nothing_fd, microseconds(0)), kc::Status::kWouldBlock) << "neither went out";
  EXPECT_EQ(a->fdFramingStats().remote_frames_skipped, 1u);
  EXPECT_EQ(a->stats().send_errors, 1u);
  EXPECT_EQ(a->stats().invalid_frames_rejected, 1u);
  EXPECT_EQ(a->stats().frames_sent, 0u);

  uint8_t bytes[64] = {};
  for (int i = 0; i < 64; ++i) bytes[i] = static_cast<uint8_t>(i);
  ASSERT_EQ(raw->sendFd(kc::makeFdFrame(0x281, kc::kFdFlagFd | kc::kFdFlagBrs, 12, bytes)), kc::Status::kOk);
  ASSERT_EQ(raw->sendFd(kc::makeFdFrame(0x282, kc::kFdFlagFd, 64, bytes)), kc::Status::kOk);
  ASSERT_EQ(raw->send(classic(0x183, 0, 3)), kc::Status::kOk);
  ASSERT_EQ(raw->sendFd(kc::makeFdFrame(0x184, kc::kFdFlagFd | kc::kFdFlagBrs | kc::kFdFlagEsi, 8, bytes)),
            kc::Status::kOk);
  ASSERT_EQ(raw->send(kc::makeFrame(0x185, KIWI_CAN_FLAG_RTR, 0)), kc::Status::kOk);
  kiwi_can_frame_t got{};
  ASSERT_EQ(a->receive(got, microseconds(0)), kc::Status::kOk);
  EXPECT_TRUE(kc::framesEqual(got, classic(0x183, 0, 3))) << kc::formatFrame(got);
  ASSERT_EQ(a->receive(got, microseconds(0)), kc::Status::kOk);
  EXPECT_TRUE(kc::framesEqual(got, kc::makeFrame(0x184, 0, 8, bytes))) << "ESI and BRS dropped: " << kc::formatFrame(got);
  ASSERT_EQ(a->receive(got, microseconds(0)), kc::Status::kOk);
  EXPECT_TRUE(kc::framesEqual(got, kc::makeFrame(0x185, KIWI_CAN_FLAG_RTR, 0))) << kc::formatFrame(got);
  EXPECT_EQ(a->receive(got, microseconds(0)), kc::Status::kWouldBlock);
  const kc::FdFramingStats s = a->fdFramingStats();
  EXPECT_EQ(s.fd_frames_too_long, 2u);
  EXPECT_EQ(s.fd_frames_received, 1u);
  EXPECT_EQ(s.classical_frames_received, 2u);
  EXPECT_EQ(a->stats().fd_frames_skipped, 2u);
  EXPECT_EQ(a->stats().frames_received, 5u) << "the inner transport's count: all five arrived";
  // receiveFd() is the inner transport's: the 12-byte frame as it is.
  ASSERT_EQ(raw->sendFd(kc::makeFdFrame(0x281, kc::kFdFlagFd | kc::kFdFlagBrs, 12, bytes)), kc::Status::kOk);
  kc::CanFdFrame fd;
  ASSERT_EQ(a->receiveFd(fd, microseconds(0)), kc::Status::kOk);
  EXPECT_EQ(fd.length, 12);
}

// A skipped frame does not end a bounded wait early: the next frame, sent later, is handed out.
TEST(FdFraming, SkippingKeepsWaitingUntilTheTimeout) {
  const std::string url = kiwi_test::uniqueBusUrl();
  auto a = framed(udpOrFail(url));
  auto raw = udpOrFail(url);
  ASSERT_TRUE(a && raw);
  uint8_t bytes[64] = {};
  ASSERT_EQ(raw->sendFd(kc::makeFdFrame(0x281, kc::kFdFlagFd, 64, bytes)), kc::Status::kOk);
  kiwi_can_frame_t got{};
  const int64_t start_ns = kiwi_test::monotonicNs();
  EXPECT_EQ(a->receive(got, microseconds(50000)), kc::Status::kTimeout);
  EXPECT_GE(kiwi_test::monotonicNs() - start_ns, 50000000);
  EXPECT_EQ(a->fdFramingStats().fd_frames_too_long, 1u);
  ASSERT_EQ(raw->sendFd(kc::makeFdFrame(0x282, kc::kFdFlagFd, 64, bytes)), kc::Status::kOk);
  ASSERT_EQ(raw->send(classic(0x183, 0, 2)), kc::Status::kOk);
  ASSERT_EQ(a->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x183u);
  EXPECT_EQ(a->fdFramingStats().fd_frames_too_long, 2u);
}

TEST(FdFraming, RefusesTransportsWithoutFd) {
  class ClassicOnly : public kc::Transport {
   public:
    kc::Status send(const kiwi_can_frame_t&) override { return kc::Status::kOk; }
    kc::Status receive(kiwi_can_frame_t&, microseconds) override { return kc::Status::kWouldBlock; }
    int pollFd() const override { return -1; }
    std::string describe() const override { return "classic-only"; }
  };
  std::string error;
  EXPECT_EQ(kc::FdFramingTransport::wrap(std::make_unique<ClassicOnly>(), &error), nullptr);
  EXPECT_EQ(error, "classic-only: does not carry CAN FD frames (classical CAN only)");
  EXPECT_EQ(kc::FdFramingTransport::wrap(nullptr, &error), nullptr);
  EXPECT_EQ(error, "FD framing: no transport to wrap");
  // The factory: a UDP bus is framed, nothing changes without fd_framing.
  const std::string url = kiwi_test::uniqueBusUrl();
  auto with = kc::openFramedTransport(url, true, &error);
  ASSERT_NE(with, nullptr) << error;
  EXPECT_NE(dynamic_cast<kc::FdFramingTransport*>(with.get()), nullptr);
  auto without = kc::openFramedTransport(url, false, &error);
  ASSERT_NE(without, nullptr) << error;
  EXPECT_NE(dynamic_cast<kc::UdpBusTransport*>(without.get()), nullptr);
  EXPECT_EQ(kc::openFramedTransport("udp://1.2.3.4:5", true, &error), nullptr);
  EXPECT_NE(error.find("can_interface 'udp://1.2.3.4:5'"), std::string::npos) << error;
}

// One control cycle's 10 frames (3 RPDO1 of 7 bytes, SYNC of 0, 3 TPDO1 and 3 TPDO2 of 8) through
// the decorator on the in-process bus at 1 Mbit/s, data 4 Mbit/s, worst-case stuffing:
// 7 bytes 33 + 104 data bits = 59 us, 0 bytes 33 + 34 = 41.5 us, 8 bytes 33 + 114 = 61.5 us:
// 3·59000 + 41500 + 6·61500 = 587500 ns (classical: 3·125 + 55 + 6·135 = 1240 us).
TEST(FdFraming, FrameTimesAreTheFdOnes) {
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(8, false, true, true), 1e6, 4e6), 61500);
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(7, false, true, true), 1e6, 4e6), 59000);
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(0, false, true, true), 1e6, 4e6), 41500);
  for (const bool fd : {true, false}) {
    kc::InProcessBusTiming timing;
    timing.bitrate_bps = 1e6;
    timing.data_bitrate_bps = 4e6;
    kc::InProcessBus bus(timing);
    std::unique_ptr<kc::Transport> master = fd ? framed(bus.connect()) : bus.connect();
    std::unique_ptr<kc::Transport> drive = fd ? framed(bus.connect()) : bus.connect();
    ASSERT_TRUE(master && drive);
    for (uint32_t node = 1; node <= 3; ++node) ASSERT_EQ(master->send(classic(0x200 + node, 0, 7)), kc::Status::kOk);
    ASSERT_EQ(master->send(kc::makeFrame(0x080, 0, 0)), kc::Status::kOk);
    for (uint32_t node = 1; node <= 3; ++node) {
      ASSERT_EQ(drive->send(classic(0x180 + node, 0, 8)), kc::Status::kOk);
      ASSERT_EQ(drive->send(classic(0x280 + node, 0, 8)), kc::Status::kOk);
    }
    while (bus.nextWireEventNs() != INT64_MAX) bus.advanceTo(bus.nextWireEventNs());
    EXPECT_EQ(bus.load().frames_delivered, 10u);
    EXPECT_EQ(bus.load().busy_ns, fd ? 587500 : 1240000) << (fd ? "FD" : "classical");
    int heard = 0;
    kiwi_can_frame_t got{};
    while (master->receive(got, microseconds(0)) == kc::Status::kOk) ++heard;
    EXPECT_EQ(heard, 6);
  }
}

// The UDP bus's wire model: 100 TPDOs of 8 bytes back to back take 100 × 61.5 us = 6.15 ms as
// FD frames, not the 13.5 ms of classical ones (the receiver hands each out at its wire end).
TEST(FdFraming, UdpBusFramesTakeTheFdWireTime) {
  const std::string url = kiwi_test::uniqueBusUrl("?bitrate=1000000&dbitrate=4000000");
  auto a = framed(udpOrFail(url));
  auto b = framed(udpOrFail(url));
  ASSERT_TRUE(a && b);
  const int64_t start_ns = kiwi_test::monotonicNs();
  for (int k = 0; k < 100; ++k) ASSERT_EQ(a->send(classic(0x181, 0, 8, static_cast<uint8_t>(k))), kc::Status::kOk);
  kiwi_can_frame_t got{};
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(b->receive(got, kArrivalTimeout_us), kc::Status::kOk) << k;
    EXPECT_EQ(got.data[0], static_cast<uint8_t>(k));
  }
  const int64_t took_ns = kiwi_test::monotonicNs() - start_ns;
  EXPECT_GE(took_ns, 6150000);
  EXPECT_LT(took_ns, 13500000) << "as long as classical frames: the FD data phase is not used";
  EXPECT_EQ(b->fdFramingStats().fd_frames_received, 100u);
}

// Per frame the decorator allocates nothing: on the UDP bus with and without the wire model and
// on the in-process bus with a timing (after a warm-up round).
TEST(FdFraming, SendAndReceiveAllocateNothing) {
  auto exchange = [](kc::Transport& a, kc::Transport& b, const std::function<void()>& step) {
    int got = 0;
    for (int k = 0; k < 20; ++k) {
      kiwi_can_frame_t out{};
      const bool sent = a.send(classic(0x181, 0, 8)) == kc::Status::kOk;
      step();
      if (sent && b.receive(out, kArrivalTimeout_us) == kc::Status::kOk && out.id == 0x181 && out.dlc == 8) ++got;
    }
    return got;
  };
  for (const std::string& option : {std::string(), std::string("?bitrate=1000000&dbitrate=4000000")}) {
    const std::string url = kiwi_test::uniqueBusUrl(option);
    auto a = framed(udpOrFail(url));
    auto b = framed(udpOrFail(url));
    ASSERT_TRUE(a && b);
    const std::function<void()> nothing = [] {};
    EXPECT_EQ(exchange(*a, *b, nothing), 20) << "warm-up " << url;
    int exchanged = 0;
    EXPECT_EQ(kiwi_test::allocationsDuring([&] { exchanged = exchange(*a, *b, nothing); }), 0) << url;
    EXPECT_EQ(exchanged, 20);
  }
  kc::InProcessBusTiming timing;
  timing.bitrate_bps = 1e6;
  timing.data_bitrate_bps = 4e6;
  kc::InProcessBus bus(timing);
  auto a = framed(bus.connect());
  auto b = framed(bus.connect());
  ASSERT_TRUE(a && b);
  int64_t now_ns = 0;
  const std::function<void()> step = [&] {
    now_ns += 100000;
    bus.advanceTo(now_ns);
  };
  EXPECT_EQ(exchange(*a, *b, step), 20) << "warm-up";
  int exchanged = 0;
  EXPECT_EQ(kiwi_test::allocationsDuring([&] { exchanged = exchange(*a, *b, step); }), 0);
  EXPECT_EQ(exchanged, 20);
}

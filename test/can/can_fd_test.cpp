// CAN FD through the CAN layer: the frame type's lengths and one-line refusals, the FD frame
// bits and times of the wire model (hand-computed from ISO 11898-1:2015's frame layout), the
// UDP bus's FD datagram and ?dbitrate=, FD round-trips with every length on the UDP bus and
// the in-process bus, mixed FD + classical traffic, and the in-process bus's wire model on
// simulated time (delivery at the wire end, bus load).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <cstring>
#include <string>
#include <time.h>
#include <vector>

#include "kiwi_controller/can/can_fd_frame.h"
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"
#include "kiwi_controller/can/wire_model.h"
#include "support/count_allocations.hpp"
#include "support/unique_bus.hpp"

namespace kc = kiwi_controller::can;
using std::chrono::microseconds;

namespace {

using kiwi_test::uniqueBusUrl;

constexpr microseconds kArrivalTimeout_us{2000000};
const int kFdLengths[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};

std::vector<uint8_t> pattern(int length, uint8_t seed) {
  std::vector<uint8_t> bytes(static_cast<std::size_t>(length) + 1);
  for (int i = 0; i <= length; ++i) bytes[static_cast<std::size_t>(i)] = static_cast<uint8_t>(seed + 7 * i);
  return bytes;
}

kc::CanFdFrame fdFrame(uint32_t id, uint8_t flags, int length, uint8_t seed = 0x10) {
  const std::vector<uint8_t> bytes = pattern(length, seed);
  return kc::makeFdFrame(id, static_cast<uint8_t>(kc::kFdFlagFd | flags), static_cast<uint8_t>(length), bytes.data());
}

// Every valid FD length, standard and extended, with BRS, ESI and neither.
std::vector<kc::CanFdFrame> everyFdFrame() {
  std::vector<kc::CanFdFrame> frames;
  for (int length : kFdLengths) {
    frames.push_back(fdFrame(0x100 + static_cast<uint32_t>(length), kc::kFdFlagBrs, length));
    frames.push_back(fdFrame(0x18DA0000u + static_cast<uint32_t>(length), KIWI_CAN_FLAG_EXTENDED, length, 0x80));
    frames.push_back(fdFrame(0x700, kc::kFdFlagBrs | kc::kFdFlagEsi, length, 0xF0));
  }
  return frames;
}

std::string openError(const std::string& url) {
  std::string error;
  auto transport = kc::openTransport(url, &error);
  EXPECT_EQ(transport, nullptr) << url;
  return error;
}

}  // namespace

TEST(CanFdFrame, LengthsAndDlcCodes) {
  for (int dlc = 0; dlc < 16; ++dlc) {
    EXPECT_EQ(kc::fdLengthOfDlc(dlc), kFdLengths[dlc]) << dlc;
    EXPECT_EQ(kc::fdDlcOfLength(kFdLengths[dlc]), dlc);
    EXPECT_TRUE(kc::isValidFdLength(kFdLengths[dlc]));
  }
  int valid = 0;
  for (int length = 0; length <= 255; ++length) valid += kc::isValidFdLength(length) ? 1 : 0;
  EXPECT_EQ(valid, 16);
  EXPECT_EQ(kc::fdDlcOfLength(9), -1);
  EXPECT_EQ(kc::fdDlcOfLength(65), -1);
  EXPECT_EQ(kc::fdLengthOfDlc(16), -1);
}

TEST(CanFdFrame, InvalidFramesAreNamedInOneLine) {
  EXPECT_EQ(kc::fdFrameProblem(fdFrame(0x123, 0, 9)),
            "CAN FD frame 0x123: length 9 is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)");
  EXPECT_EQ(kc::fdFrameProblem(fdFrame(0x123, 0, 63)),
            "CAN FD frame 0x123: length 63 is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)");
  EXPECT_EQ(kc::fdFrameProblem(fdFrame(0x123, 0, 65)),
            "CAN FD frame 0x123: length 65 is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)");
  EXPECT_EQ(kc::fdFrameProblem(fdFrame(0x123, KIWI_CAN_FLAG_RTR, 8)), "CAN FD frame 0x123: CAN FD has no remote frames (RTR)");
  EXPECT_EQ(kc::fdFrameProblem(fdFrame(0x800, 0, 8)), "CAN FD frame 0x800: id above 11 bits (a standard frame)");
  EXPECT_EQ(kc::fdFrameProblem(fdFrame(0x20000000, KIWI_CAN_FLAG_EXTENDED, 8)), "CAN FD frame 0x20000000: id above 29 bits");
  EXPECT_EQ(kc::fdFrameProblem(kc::makeFdFrame(0x123, 0, 12)),
            "CAN frame 0x123: length 12 is above 8 (a classical frame; set the FD flag)");
  EXPECT_EQ(kc::fdFrameProblem(kc::makeFdFrame(0x123, kc::kFdFlagBrs, 8)),
            "CAN frame 0x123: BRS / ESI only exist on CAN FD frames");
  EXPECT_EQ(kc::fdFrameProblem(kc::makeFdFrame(0x123, 0x40, 8)), "CAN frame 0x123: unknown flag bits 0x40");
  for (const kc::CanFdFrame& frame : everyFdFrame()) EXPECT_EQ(kc::fdFrameProblem(frame), "") << kc::formatFdFrame(frame);
  EXPECT_EQ(kc::formatFdFrame(fdFrame(0x123, kc::kFdFlagBrs, 12, 0)), "0x123 FD BRS [12] 00 07 0E 15 1C 23 2A 31 38 3F 46 4D");
}

TEST(CanFdFrame, ClassicalFramesConvertWithoutLoss) {
  const uint8_t bytes[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  const kiwi_can_frame_t classic = kc::makeFrame(0x18DAF110, KIWI_CAN_FLAG_EXTENDED, 8, bytes);
  const kc::CanFdFrame as_fd = kc::toFdFrame(classic);
  EXPECT_EQ(as_fd.length, 8);
  EXPECT_EQ(as_fd.flags, KIWI_CAN_FLAG_EXTENDED);
  kiwi_can_frame_t back{};
  ASSERT_TRUE(kc::toClassicFrame(as_fd, &back));
  EXPECT_TRUE(kc::framesEqual(back, classic));
  EXPECT_FALSE(kc::toClassicFrame(fdFrame(0x123, 0, 8), &back)) << "an FD frame is not a classical one, even with 8 bytes";
  EXPECT_EQ(sizeof(kiwi_can_frame_t), 16u) << "the firmware's frame stays classical";
}

// Hand-computed (base id, BRS, worst-case stuffing): nominal 17 + 13 + ⌊15/4⌋ = 33 bits;
// data 32 + 8n (CRC-17) or 37 + 8n (CRC-21) plus the dynamic stuff bits ⌊(21 + 8n)/4⌋ − 3.
TEST(CanFdWireModel, FrameBitsByHand) {
  struct Row {
    int n;
    int data_bits;
  };
  for (const Row& row : {Row{0, 34}, Row{8, 114}, Row{12, 154}, Row{16, 194}, Row{20, 239}, Row{64, 679}}) {
    const kc::FrameBits bits = kc::fdFrameBits(row.n, false, true, true);
    EXPECT_EQ(bits.nominal, 33) << row.n;
    EXPECT_EQ(bits.data, row.data_bits) << row.n;
  }
  // No stuff bits: 30 nominal; data 32 (n = 0), 549 (n = 64).
  EXPECT_EQ(kc::fdFrameBits(0, false, true, false).nominal, 30);
  EXPECT_EQ(kc::fdFrameBits(0, false, true, false).data, 32);
  EXPECT_EQ(kc::fdFrameBits(64, false, true, false).data, 549);
  // Without BRS everything at the nominal rate: 30 + 549 + 133 stuff bits.
  EXPECT_EQ(kc::fdFrameBits(64, false, false, true).nominal, 712);
  EXPECT_EQ(kc::fdFrameBits(64, false, false, true).data, 0);
  // Extended: 36 + 13 + ⌊34/4⌋ = 57 nominal; data 549 + ⌊552/4⌋ − 8 = 679.
  EXPECT_EQ(kc::fdFrameBits(64, true, true, true).nominal, 57);
  EXPECT_EQ(kc::fdFrameBits(64, true, true, true).data, 679);
  // A length between the FD lengths counts as the next one (9 -> 12).
  EXPECT_EQ(kc::fdFrameBits(9, false, true, true).data, 154);
  // frameBits: the frame's flags decide; a classical frame is all nominal.
  EXPECT_EQ(kc::frameBits(fdFrame(0x100, kc::kFdFlagBrs, 64), true).data, 679);
  EXPECT_EQ(kc::frameBits(fdFrame(0x100, 0, 64), true).nominal, 712);
  EXPECT_EQ(kc::frameBits(kc::toFdFrame(kc::makeFrame(0x100, 0, 8)), true).nominal, 135);
  EXPECT_EQ(kc::frameBits(kc::toFdFrame(kc::makeFrame(0x100, 0, 8)), true).data, 0);
}

TEST(CanFdWireModel, FrameTimesByHand) {
  // 500 kbit/s arbitration (2000 ns a bit), 2 Mbit/s data (500 ns a bit).
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(0, false, true, true), 500000.0, 2000000.0), 83000);    // 33·2000 + 34·500
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(8, false, true, true), 500000.0, 2000000.0), 123000);   // + 114·500
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(64, false, true, true), 500000.0, 2000000.0), 405500);  // + 679·500
  // 1 Mbit/s with 5 and 8 Mbit/s data.
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(64, false, true, true), 1e6, 5e6), 168800);  // 33000 + 679·200
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(64, false, true, true), 1e6, 8e6), 117875);  // 33000 + 679·125
  // No data bitrate: the data phase at the nominal rate.
  EXPECT_EQ(kc::frameTimeNs(kc::fdFrameBits(8, false, true, true), 500000.0, 0.0), 294000);  // 147·2000
  // Against a classical 8-byte frame at 500 kbit/s: 135 bits, 270 us.
  EXPECT_EQ(kc::frameTimeNs(kc::frameBits(kc::toFdFrame(kc::makeFrame(0x100, 0, 8)), true), 500000.0, 2000000.0), 270000);
}

TEST(CanFdWireModel, FdFramesContendWithClassicalOnes) {
  kc::WireBus bus = kc::makeWireBus(500000.0, true, 2000000.0);
  ASSERT_TRUE(kc::wireOffer(bus, fdFrame(0x200, kc::kFdFlagBrs, 64), 0, 1));
  ASSERT_TRUE(kc::wireOffer(bus, kc::makeFrame(0x100, 0, 8), 0, 2));
  ASSERT_TRUE(kc::wireOffer(bus, fdFrame(0x100u << 18, KIWI_CAN_FLAG_EXTENDED | kc::kFdFlagBrs, 8), 0, 3));
  kc::wireAdvance(bus, INT64_MAX);
  kc::WireEntry entry;
  ASSERT_TRUE(kc::wirePopDue(bus, INT64_MAX, &entry));
  EXPECT_EQ(entry.frame.id, 0x100u) << "standard 0x100 first";
  EXPECT_EQ(entry.end_ns, 270000);
  ASSERT_TRUE(kc::wirePopDue(bus, INT64_MAX, &entry));
  EXPECT_EQ(entry.frame.id, 0x100u << 18) << "extended with base 0x100 next";
  // 57 nominal bits (36 + 13 + 8) and 114 data bits (96 + ⌊104/4⌋ − 8).
  EXPECT_EQ(entry.data_bits, 114);
  EXPECT_EQ(entry.end_ns, 270000 + 57 * 2000 + 114 * 500);
  ASSERT_TRUE(kc::wirePopDue(bus, INT64_MAX, &entry));
  EXPECT_EQ(entry.frame.id, 0x200u);
  EXPECT_EQ(entry.frame.length, 64);
  EXPECT_EQ(entry.end_ns, 270000 + 171000 + 405500);
}

TEST(CanFdUdpWire, FdDatagramRoundTripsAndClassicalStaysThirtyTwoBytes) {
  for (const kc::CanFdFrame& frame : everyFdFrame()) {
    kc::udp_wire::FdDatagram datagram;
    datagram.sender_id = 0x0123456789ABCDEFull;
    datagram.sequence = 77;
    datagram.frame = frame;
    uint8_t bytes[kc::udp_wire::kFdDatagramSize];
    ASSERT_EQ(kc::udp_wire::encodeFd(datagram, bytes), 88u);
    EXPECT_EQ(bytes[4], 2);
    EXPECT_EQ(bytes[5], frame.flags);
    EXPECT_EQ(bytes[6], frame.length);
    for (std::size_t i = 24u + frame.length; i < 88; ++i) EXPECT_EQ(bytes[i], 0) << "padding at " << i;
    kc::udp_wire::FdDatagram decoded;
    ASSERT_EQ(kc::udp_wire::decodeFd(bytes, 88, &decoded), kc::udp_wire::DecodeResult::kOk);
    EXPECT_TRUE(kc::fdFramesEqual(decoded.frame, frame)) << kc::formatFdFrame(decoded.frame);
    EXPECT_EQ(decoded.sender_id, datagram.sender_id);
    EXPECT_EQ(decoded.sequence, 77u);
    kc::udp_wire::Datagram classic;
    EXPECT_EQ(kc::udp_wire::decode(bytes, 88, &classic), kc::udp_wire::DecodeResult::kWrongSize)
        << "a classical-only reader drops FD datagrams";
  }
  kc::udp_wire::FdDatagram datagram;
  datagram.frame = kc::toFdFrame(kc::makeFrame(0x181, 0, 2));
  uint8_t bytes[kc::udp_wire::kFdDatagramSize];
  ASSERT_EQ(kc::udp_wire::encodeFd(datagram, bytes), 32u) << "a classical frame keeps the 32-byte datagram";
  EXPECT_EQ(bytes[4], 1);
  kc::udp_wire::FdDatagram decoded;
  EXPECT_EQ(kc::udp_wire::decodeFd(bytes, 32, &decoded), kc::udp_wire::DecodeResult::kOk);
  // Broken FD datagrams.
  datagram.frame = fdFrame(0x123, 0, 12);
  ASSERT_EQ(kc::udp_wire::encodeFd(datagram, bytes), 88u);
  auto broken = [&](std::size_t offset, uint8_t value) {
    uint8_t copy[kc::udp_wire::kFdDatagramSize];
    std::memcpy(copy, bytes, sizeof copy);
    copy[offset] = value;
    return kc::udp_wire::decodeFd(copy, sizeof copy, &decoded);
  };
  using R = kc::udp_wire::DecodeResult;
  EXPECT_EQ(broken(6, 13), R::kInvalidFrame) << "length 13";
  EXPECT_EQ(broken(5, 0), R::kInvalidFrame) << "version 2 without the FD flag";
  EXPECT_EQ(broken(4, 3), R::kBadVersion);
  EXPECT_EQ(broken(7, 1), R::kBadReserved);
  EXPECT_EQ(broken(0, 'X'), R::kBadMagic);
  EXPECT_EQ(kc::udp_wire::decodeFd(bytes, 87, &decoded), R::kWrongSize);
}

TEST(CanFdUdpBus, DataBitrateOptionIsParsedStrictly) {
  kc::UdpBusAddress address;
  std::string error;
  ASSERT_TRUE(kc::parseUdpBusUrl("udp://239.1.2.3:30000?bitrate=500000&dbitrate=2000000", &address, &error)) << error;
  EXPECT_EQ(address.bitrate_bps, 500000u);
  EXPECT_EQ(address.data_bitrate_bps, 2000000u);
  ASSERT_TRUE(kc::parseUdpBusUrl("udp://239.1.2.3:30000?dbitrate=8000000&bitrate=1000000", &address, &error)) << error;
  EXPECT_EQ(address.data_bitrate_bps, 8000000u);
  ASSERT_TRUE(kc::parseUdpBusUrl("udp://239.1.2.3:30000?bitrate=500000", &address, &error)) << error;
  EXPECT_EQ(address.data_bitrate_bps, 0u);
  EXPECT_EQ(openError("udp://239.1.2.3:30000?dbitrate=2000000"),
            "can_interface 'udp://239.1.2.3:30000?dbitrate=2000000': dbitrate needs a bitrate (?bitrate=N&dbitrate=D)");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=500000&dbitrate=250000"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=500000&dbitrate=250000': dbitrate '250000' is below the "
            "bitrate 500000 (expected D in bitrate..8000000)");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=500000&dbitrate=8000001"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=500000&dbitrate=8000001': dbitrate '8000001' is not a whole "
            "number of bit/s in bitrate..8000000");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=500000&dbitrate=2M"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=500000&dbitrate=2M': dbitrate '2M' is not a whole number of "
            "bit/s in bitrate..8000000");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=500000&dbitrate=2000000&dbitrate=4000000"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=500000&dbitrate=2000000&dbitrate=4000000': dbitrate given twice");
}

TEST(CanFdUdpBus, EveryFdLengthRoundTripsAndInvalidOnesAreRefused) {
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(a->carriesFd());
  EXPECT_EQ(a->fdUnavailableReason(), "");
  const std::vector<kc::CanFdFrame> frames = everyFdFrame();
  for (const kc::CanFdFrame& frame : frames) {
    ASSERT_EQ(a->sendFd(frame), kc::Status::kOk) << kc::formatFdFrame(frame);
    kc::CanFdFrame got;
    ASSERT_EQ(b->receiveFd(got, kArrivalTimeout_us), kc::Status::kOk) << kc::formatFdFrame(frame);
    EXPECT_TRUE(kc::fdFramesEqual(got, frame)) << kc::formatFdFrame(got) << " vs " << kc::formatFdFrame(frame);
  }
  for (int length : {9, 10, 13, 33, 63, 65, 255})
    EXPECT_EQ(a->sendFd(fdFrame(0x123, 0, length)), kc::Status::kInvalidFrame) << length;
  EXPECT_EQ(a->sendFd(fdFrame(0x123, KIWI_CAN_FLAG_RTR, 8)), kc::Status::kInvalidFrame);
  EXPECT_EQ(a->stats().invalid_frames_rejected, 8u);
  EXPECT_EQ(a->stats().frames_sent, frames.size());
  EXPECT_EQ(b->stats().frames_received, frames.size());
  kc::CanFdFrame nothing;
  EXPECT_EQ(b->receiveFd(nothing, microseconds(0)), kc::Status::kWouldBlock) << "refused frames never reach the bus";
}

// Mixed traffic: receiveFd() sees both kinds in order; a classical receive() sees the
// classical frames only and counts the FD ones it skipped.
TEST(CanFdUdpBus, MixedTrafficAndClassicalReceivers) {
  const std::string url = uniqueBusUrl();
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto fd_reader = kiwi_test::openUdpBusOrFail(url);
  auto classic_reader = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && fd_reader && classic_reader);
  const uint8_t bytes[8] = {9, 8, 7, 6, 5, 4, 3, 2};
  ASSERT_EQ(a->send(kc::makeFrame(0x181, 0, 8, bytes)), kc::Status::kOk);
  ASSERT_EQ(a->sendFd(fdFrame(0x182, kc::kFdFlagBrs, 64)), kc::Status::kOk);
  ASSERT_EQ(a->sendFd(kc::toFdFrame(kc::makeFrame(0x183, KIWI_CAN_FLAG_RTR, 4))), kc::Status::kOk);
  ASSERT_EQ(a->sendFd(fdFrame(0x184, 0, 12)), kc::Status::kOk);
  ASSERT_EQ(a->send(kc::makeFrame(0x185, 0, 1, bytes)), kc::Status::kOk);
  const uint32_t all_ids[5] = {0x181, 0x182, 0x183, 0x184, 0x185};
  for (uint32_t id : all_ids) {
    kc::CanFdFrame got;
    ASSERT_EQ(fd_reader->receiveFd(got, kArrivalTimeout_us), kc::Status::kOk);
    EXPECT_EQ(got.id, id);
  }
  for (uint32_t id : {0x181u, 0x183u, 0x185u}) {
    kiwi_can_frame_t got{};
    ASSERT_EQ(classic_reader->receive(got, kArrivalTimeout_us), kc::Status::kOk);
    EXPECT_EQ(got.id, id);
  }
  EXPECT_EQ(classic_reader->stats().fd_frames_skipped, 2u);
  EXPECT_EQ(classic_reader->stats().frames_received, 3u);
  EXPECT_EQ(fd_reader->stats().fd_frames_skipped, 0u);
}

// ?bitrate=125000&dbitrate=1000000: a 64-byte FD frame with BRS takes 33 bits of 8 us and
// 679 of 1 us (943 us); without BRS 712 bits of 8 us (5696 us).
TEST(CanFdUdpBus, FdFramesTakeTheirWireTime) {
  const std::string url = uniqueBusUrl("?bitrate=125000&dbitrate=1000000");
  auto a = kiwi_test::openUdpBusOrFail(url);
  auto b = kiwi_test::openUdpBusOrFail(url);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(b->udpStats().data_bitrate_bps, 1000000u);
  constexpr int64_t kSlackNs = 200000000;
  for (const auto& [flags, wire_ns] : {std::pair<uint8_t, int64_t>{kc::kFdFlagBrs, 943000},
                                       std::pair<uint8_t, int64_t>{0, 5696000}}) {
    const int64_t sent_ns = kiwi_test::monotonicNs();
    ASSERT_EQ(a->sendFd(fdFrame(0x123, flags, 64)), kc::Status::kOk);
    kc::CanFdFrame got;
    ASSERT_EQ(b->receiveFd(got, kArrivalTimeout_us), kc::Status::kOk);
    const int64_t took_ns = kiwi_test::monotonicNs() - sent_ns;
    EXPECT_EQ(got.length, 64);
    EXPECT_EQ(got.flags, kc::kFdFlagFd | flags);
    EXPECT_GE(took_ns, wire_ns) << "flags " << int(flags);
    EXPECT_LT(took_ns, wire_ns + kSlackNs);
  }
}

TEST(CanFdInProcessBus, EveryFdLengthRoundTripsAndInvalidOnesAreRefused) {
  kc::InProcessBus bus;
  auto a = bus.connect();
  auto b = bus.connect();
  EXPECT_TRUE(a->carriesFd());
  const std::vector<kc::CanFdFrame> frames = everyFdFrame();
  for (const kc::CanFdFrame& frame : frames) {
    ASSERT_EQ(a->sendFd(frame), kc::Status::kOk);
    kc::CanFdFrame got;
    ASSERT_EQ(b->receiveFd(got, microseconds(0)), kc::Status::kOk);
    EXPECT_TRUE(kc::fdFramesEqual(got, frame)) << kc::formatFdFrame(got) << " vs " << kc::formatFdFrame(frame);
  }
  for (int length : {9, 15, 17, 40, 65})
    EXPECT_EQ(a->sendFd(fdFrame(0x123, 0, length)), kc::Status::kInvalidFrame) << length;
  EXPECT_EQ(a->stats().invalid_frames_rejected, 5u);
  kc::CanFdFrame nothing;
  EXPECT_EQ(b->receiveFd(nothing, microseconds(0)), kc::Status::kWouldBlock);
  EXPECT_EQ(a->receiveFd(nothing, microseconds(0)), kc::Status::kWouldBlock) << "the sender does not hear itself";
}

TEST(CanFdInProcessBus, MixedTrafficAndClassicalReceivers) {
  kc::InProcessBus bus;
  auto a = bus.connect();
  auto b = bus.connect();
  const uint8_t bytes[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  ASSERT_EQ(a->sendFd(fdFrame(0x200, kc::kFdFlagBrs, 48)), kc::Status::kOk);
  ASSERT_EQ(a->send(kc::makeFrame(0x201, 0, 8, bytes)), kc::Status::kOk);
  ASSERT_EQ(a->sendFd(fdFrame(0x202, 0, 8)), kc::Status::kOk);
  kiwi_can_frame_t got{};
  ASSERT_EQ(b->receive(got, microseconds(0)), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x201u);
  EXPECT_EQ(b->receive(got, microseconds(0)), kc::Status::kWouldBlock);
  EXPECT_EQ(b->stats().fd_frames_skipped, 2u);
}

// A transport without FD (the default implementation): classical frames pass through
// sendFd, FD frames are kNotSupported and the reason names the transport.
TEST(CanFdTransport, ClassicalTransportsRefuseFdFrames) {
  class ClassicOnly : public kc::Transport {
   public:
    kc::Status send(const kiwi_can_frame_t&) override {
      ++sent;
      return kc::Status::kOk;
    }
    kc::Status receive(kiwi_can_frame_t&, microseconds) override { return kc::Status::kWouldBlock; }
    int pollFd() const override { return -1; }
    std::string describe() const override { return "classic-only"; }
    int sent = 0;
  } transport;
  EXPECT_EQ(transport.sendFd(kc::toFdFrame(kc::makeFrame(0x100, 0, 2))), kc::Status::kOk);
  EXPECT_EQ(transport.sent, 1);
  EXPECT_EQ(transport.sendFd(fdFrame(0x100, 0, 12)), kc::Status::kNotSupported);
  EXPECT_EQ(transport.sendFd(fdFrame(0x100, 0, 13)), kc::Status::kInvalidFrame);
  EXPECT_EQ(transport.sent, 1);
  EXPECT_EQ(transport.fdUnavailableReason(), "classic-only: does not carry CAN FD frames (classical CAN only)");
  EXPECT_STREQ(kc::toString(kc::Status::kNotSupported), "not supported (no CAN FD)");
}

// The wire model on the bus's own clock: nothing arrives before its wire end.
TEST(CanFdInProcessBus, BitrateDelaysDeliveryBySimulatedFrameTime) {
  kc::InProcessBusTiming timing;
  timing.bitrate_bps = 500000.0;
  timing.data_bitrate_bps = 2000000.0;
  kc::InProcessBus bus(timing);
  auto a = bus.connect();
  auto b = bus.connect();
  auto c = bus.connect();
  const uint8_t bytes[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  ASSERT_EQ(a->sendFd(fdFrame(0x200, kc::kFdFlagBrs, 64)), kc::Status::kOk);
  ASSERT_EQ(b->send(kc::makeFrame(0x100, 0, 8, bytes)), kc::Status::kOk);
  kc::CanFdFrame got;
  EXPECT_EQ(c->receiveFd(got, microseconds(0)), kc::Status::kWouldBlock) << "on the wire, not through";
  EXPECT_EQ(bus.nextWireEventNs(), 0);
  bus.advanceTo(269999);
  EXPECT_EQ(c->receiveFd(got, microseconds(0)), kc::Status::kWouldBlock);
  EXPECT_EQ(bus.nextWireEventNs(), 270000) << "0x100 won arbitration at 0: 135 bits at 500 kbit/s";
  bus.advanceTo(270000);
  ASSERT_EQ(c->receiveFd(got, microseconds(0)), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x100u);
  bus.advanceTo(675499);
  EXPECT_EQ(c->receiveFd(got, microseconds(0)), kc::Status::kWouldBlock);
  bus.advanceTo(675500);  // 270000 + 33·2000 + 679·500
  ASSERT_EQ(c->receiveFd(got, microseconds(0)), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x200u);
  EXPECT_EQ(got.length, 64);
  kiwi_can_frame_t classic{};
  ASSERT_EQ(a->receive(classic, microseconds(0)), kc::Status::kOk);
  EXPECT_EQ(classic.id, 0x100u);
  EXPECT_EQ(b->receive(classic, microseconds(0)), kc::Status::kWouldBlock);
  EXPECT_EQ(b->stats().fd_frames_skipped, 1u);
  const kc::InProcessBusLoad load = bus.load();
  EXPECT_EQ(load.frames_delivered, 2u);
  EXPECT_EQ(load.busy_ns, 675500);
  EXPECT_EQ(load.now_ns, 675500);
  EXPECT_EQ(bus.nextWireEventNs(), INT64_MAX);
}

// One control cycle's traffic (3 RPDO1 of 7 bytes, a SYNC, 3 TPDO1 and 3 TPDO2 of 8 bytes)
// offered at each 1 ms tick for 10 ms. Classical at 1 Mbit/s: 1240 bits a cycle (worst-case
// stuffing) > 1000, the bus never idles and the 100th frame ends at 12.4 ms. As FD frames
// with BRS at 1/5 Mbit/s (SYNC stays classical): 3·53800 + 55000 + 6·55800 = 551200 ns a
// cycle, 55.12 % load, each cycle through before the next tick.
TEST(CanFdInProcessBus, BusLoadOnSimulatedTime) {
  for (const bool fd : {false, true}) {
    kc::InProcessBusTiming timing;
    timing.bitrate_bps = 1e6;
    timing.data_bitrate_bps = fd ? 5e6 : 0.0;
    kc::InProcessBus bus(timing);
    auto master = bus.connect();
    std::vector<std::unique_ptr<kc::Transport>> amplifiers;
    for (int k = 0; k < 3; ++k) amplifiers.push_back(bus.connect());
    auto pdo = [fd](uint32_t id, int length) {
      return fd ? fdFrame(id, kc::kFdFlagBrs, length) : kc::toFdFrame(kc::makeFrame(id, 0, static_cast<uint8_t>(length)));
    };
    int64_t last_cycle_end_ns = 0;
    for (int cycle = 0; cycle < 10; ++cycle) {
      bus.advanceTo(cycle * 1000000LL);
      for (uint32_t node = 1; node <= 3; ++node) ASSERT_EQ(master->sendFd(pdo(0x200 + node, 7)), kc::Status::kOk);
      ASSERT_EQ(master->send(kc::makeFrame(0x080, 0, 0)), kc::Status::kOk);
      for (uint32_t node = 1; node <= 3; ++node) {
        ASSERT_EQ(amplifiers[node - 1]->sendFd(pdo(0x180 + node, 8)), kc::Status::kOk);
        ASSERT_EQ(amplifiers[node - 1]->sendFd(pdo(0x280 + node, 8)), kc::Status::kOk);
      }
      while (bus.nextWireEventNs() < (cycle + 1) * 1000000LL) bus.advanceTo(bus.nextWireEventNs());
      last_cycle_end_ns = bus.load().now_ns;
    }
    const kc::InProcessBusLoad at_10ms = bus.load();
    if (!fd) {
      EXPECT_LT(at_10ms.frames_delivered, 100u) << "overloaded: frames still queued at 10 ms";
      while (bus.nextWireEventNs() != INT64_MAX) bus.advanceTo(bus.nextWireEventNs());
      EXPECT_EQ(bus.load().frames_delivered, 100u);
      EXPECT_EQ(bus.load().now_ns, 12400000);
      EXPECT_EQ(bus.load().busy_ns, 12400000);
    } else {
      EXPECT_EQ(at_10ms.frames_delivered, 100u);
      EXPECT_EQ(at_10ms.busy_ns, 5512000);
      EXPECT_EQ(last_cycle_end_ns, 9000000 + 551200);
    }
    // The master hears the 6 TPDOs of each cycle.
    int heard = 0;
    kc::CanFdFrame got;
    while (master->receiveFd(got, microseconds(0)) == kc::Status::kOk) ++heard;
    EXPECT_EQ(heard, 60) << (fd ? "FD" : "classical");
  }
}

// send()/receive() allocate nothing, FD frames included: the UDP bus with and without the
// wire model, the in-process bus with and without a timing (after a warm-up round).
TEST(CanFdTransport, FdSendAndReceiveAllocateNothing) {
  const kc::CanFdFrame fd = fdFrame(0x123, kc::kFdFlagBrs, 64);
  const kiwi_can_frame_t classic = kc::makeFrame(0x124, 0, 8);
  auto exchange = [&](kc::Transport& a, kc::Transport& b, const std::function<void()>& step) {
    int got_both = 0;
    for (int k = 0; k < 20; ++k) {
      kc::CanFdFrame out;
      kiwi_can_frame_t classic_out{};
      const bool sent = a.sendFd(fd) == kc::Status::kOk && a.send(classic) == kc::Status::kOk;
      step();
      // receive() skips the FD frame and hands out the classical one; then one more of each.
      const bool received = b.receive(classic_out, kArrivalTimeout_us) == kc::Status::kOk && classic_out.id == 0x124;
      const bool sent_again = a.sendFd(fd) == kc::Status::kOk;
      step();
      const bool received_fd = b.receiveFd(out, kArrivalTimeout_us) == kc::Status::kOk && out.length == 64;
      if (sent && received && sent_again && received_fd) ++got_both;
    }
    return got_both;
  };
  const std::function<void()> nothing = [] {};
  // The counter counts: building the refusal line allocates.
  std::string line;
  EXPECT_GT(kiwi_test::allocationsDuring([&] { line = kc::fdFrameProblem(fdFrame(0x123, 0, 9)); }), 0);
  for (const std::string& option : {std::string(), std::string("?bitrate=1000000&dbitrate=8000000")}) {
    const std::string url = uniqueBusUrl(option);
    auto a = kiwi_test::openUdpBusOrFail(url);
    auto b = kiwi_test::openUdpBusOrFail(url);
    ASSERT_TRUE(a && b);
    EXPECT_EQ(exchange(*a, *b, nothing), 20) << "warm-up " << url;
    int exchanged = 0;
    EXPECT_EQ(kiwi_test::allocationsDuring([&] { exchanged = exchange(*a, *b, nothing); }), 0) << url;
    EXPECT_EQ(exchanged, 20);
  }
  for (const double bitrate : {0.0, 500000.0}) {
    kc::InProcessBusTiming timing;
    timing.bitrate_bps = bitrate;
    timing.data_bitrate_bps = 2 * bitrate;
    kc::InProcessBus bus(timing);
    auto a = bus.connect();
    auto b = bus.connect();
    int64_t now_ns = 0;
    const std::function<void()> step = [&] {
      now_ns += 2000000;  // the FD and the classical frame take 1.015 ms at 500 k / 1 M
      bus.advanceTo(now_ns);
    };
    EXPECT_EQ(exchange(*a, *b, step), 20) << "warm-up at " << bitrate;
    int exchanged = 0;
    EXPECT_EQ(kiwi_test::allocationsDuring([&] { exchanged = exchange(*a, *b, step); }), 0) << bitrate;
    EXPECT_EQ(exchanged, 20);
  }
}

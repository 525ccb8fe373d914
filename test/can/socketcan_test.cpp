// SocketCAN transport on a real vcan interface (vcan0 unless KIWI_CAN_TEST_IFACE
// is set). Run through test/can/run_socketcan_test.sh, which uses the host's
// vcan0 when the kernel has one and a qemu VM (tools/vcan_vm) otherwise.
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "kiwi_controller/can/socketcan_transport.h"
#include "kiwi_controller/can/transport.h"

namespace kc = kiwi_controller::can;
using std::chrono::microseconds;

namespace {

constexpr microseconds kArrivalTimeout_us{2000000};

std::string testInterface() {
  const char* name = std::getenv("KIWI_CAN_TEST_IFACE");
  return name != nullptr && *name != '\0' ? name : "vcan0";
}

// A vcan with MTU 72 (CANFD_MTU), set up by run_socketcan_test.sh next to the classical one.
std::string fdTestInterface() {
  const char* name = std::getenv("KIWI_CAN_TEST_FD_IFACE");
  return name != nullptr && *name != '\0' ? name : "vcan1";
}

class SocketCanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    a_ = kc::SocketCanTransport::open(testInterface(), &error);
    ASSERT_NE(a_, nullptr) << error;
    b_ = kc::SocketCanTransport::open(testInterface(), &error);
    ASSERT_NE(b_, nullptr) << error;
  }

  void expectReceives(kc::Transport& transport, const kiwi_can_frame_t& expected) {
    kiwi_can_frame_t got{};
    ASSERT_EQ(transport.receive(got, kArrivalTimeout_us), kc::Status::kOk);
    EXPECT_TRUE(kc::framesEqual(got, expected)) << "got " << kc::formatFrame(got) << ", expected " << kc::formatFrame(expected);
  }

  void expectNothingPending(kc::Transport& transport) {
    kiwi_can_frame_t got{};
    EXPECT_EQ(transport.receive(got, microseconds(0)), kc::Status::kWouldBlock) << "unexpected " << kc::formatFrame(got);
  }

  std::unique_ptr<kc::SocketCanTransport> a_;
  std::unique_ptr<kc::SocketCanTransport> b_;
};

// A plain CAN_RAW socket, to check the bits on the wire independently of the transport.
class RawCanSocket {
 public:
  explicit RawCanSocket(const std::string& interface_name) {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    EXPECT_GE(fd_, 0) << std::strerror(errno);
    const can_err_mask_t all_errors = CAN_ERR_MASK;
    EXPECT_EQ(::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &all_errors, sizeof(all_errors)), 0);
    timeval receive_timeout{2, 0};
    EXPECT_EQ(::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &receive_timeout, sizeof(receive_timeout)), 0);
    sockaddr_can address{};
    address.can_family = AF_CAN;
    address.can_ifindex = static_cast<int>(::if_nametoindex(interface_name.c_str()));
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0) << std::strerror(errno);
  }
  ~RawCanSocket() { ::close(fd_); }
  bool write(const can_frame& frame) { return ::write(fd_, &frame, sizeof(frame)) == sizeof(frame); }
  bool read(can_frame* frame) { return ::read(fd_, frame, sizeof(*frame)) == sizeof(*frame); }

 private:
  int fd_ = -1;
};

}  // namespace

TEST_F(SocketCanTest, OpensWithEveryErrorClassEnabled) {
  EXPECT_EQ(a_->errorFilterMask(), static_cast<uint32_t>(CAN_ERR_MASK));
  EXPECT_EQ(a_->describe(), "socketcan:" + testInterface());
  EXPECT_GE(a_->pollFd(), 0);
}

TEST_F(SocketCanTest, EveryFrameKindCrossesAndOwnFramesAreNotEchoed) {
  const uint8_t bytes[8] = {0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF};
  std::vector<kiwi_can_frame_t> frames = {
      kc::makeFrame(0x123, 0, 8, bytes),
      kc::makeFrame(0x7FF, 0, 0),
      kc::makeFrame(0x1FFFFFFF, KIWI_CAN_FLAG_EXTENDED, 8, bytes),
      kc::makeFrame(0x00000800, KIWI_CAN_FLAG_EXTENDED, 0),
      kc::makeFrame(0x321, KIWI_CAN_FLAG_RTR, 0),
      kc::makeFrame(0x18DAF110, KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR, 8),
  };
  for (uint8_t dlc = 0; dlc <= 8; ++dlc) frames.push_back(kc::makeFrame(0x600 + dlc, 0, dlc, bytes));
  for (const auto& frame : frames) {
    ASSERT_EQ(a_->send(frame), kc::Status::kOk) << kc::formatFrame(frame) << " errno " << a_->stats().last_errno;
    expectReceives(*b_, frame);
  }
  expectNothingPending(*a_);
  expectNothingPending(*b_);
  EXPECT_EQ(a_->stats().frames_sent, frames.size());
  EXPECT_EQ(b_->stats().frames_received, frames.size());
  EXPECT_EQ(a_->stats().frames_received, 0u);
}

TEST_F(SocketCanTest, FlagsMapToLinuxCanIdBits) {
  RawCanSocket raw(testInterface());
  // transport -> wire
  ASSERT_EQ(a_->send(kc::makeFrame(0x1234567, KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR, 2)), kc::Status::kOk);
  can_frame on_wire{};
  ASSERT_TRUE(raw.read(&on_wire));
  EXPECT_EQ(on_wire.can_id, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1234567u);
  EXPECT_EQ(on_wire.len, 2);
  // wire -> transport
  can_frame standard{};
  standard.can_id = 0x5A5;
  standard.len = 3;
  standard.data[0] = 0xAA;
  standard.data[1] = 0xBB;
  standard.data[2] = 0xCC;
  ASSERT_TRUE(raw.write(standard));
  // a_ did not see its own RTR frame, so the raw frame is the next thing it reads.
  kiwi_can_frame_t got{};
  ASSERT_EQ(a_->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x5A5u);
  EXPECT_EQ(got.flags, 0);
  EXPECT_EQ(got.dlc, 3);
  EXPECT_EQ(got.data[0], 0xAA);
  EXPECT_EQ(got.data[2], 0xCC);
  // b_ saw both, in bus order.
  ASSERT_EQ(b_->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x1234567u);
  EXPECT_EQ(got.flags, KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR);
  EXPECT_EQ(got.dlc, 2);
  ASSERT_EQ(b_->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x5A5u);
  expectNothingPending(*b_);
}

TEST_F(SocketCanTest, ErrorFramesAreDeliveredAndBusOffIsTracked) {
  RawCanSocket raw(testInterface());
  can_frame bus_off{};
  bus_off.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  bus_off.len = CAN_ERR_DLC;
  ASSERT_TRUE(raw.write(bus_off)) << std::strerror(errno);
  kiwi_can_frame_t got{};
  ASSERT_EQ(b_->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.flags, KIWI_CAN_FLAG_ERROR);
  EXPECT_EQ(got.id, static_cast<uint32_t>(CAN_ERR_BUSOFF));
  EXPECT_EQ(got.dlc, CAN_ERR_DLC);
  kc::TransportStats stats = b_->stats();
  EXPECT_EQ(stats.error_frames_received, 1u);
  EXPECT_EQ(stats.bus_off_events, 1u);
  EXPECT_TRUE(stats.bus_off);

  // Through the transport as well: an error frame sent by a_ reaches b_.
  ASSERT_EQ(a_->send(kc::makeFrame(CAN_ERR_RESTARTED, KIWI_CAN_FLAG_ERROR, CAN_ERR_DLC)), kc::Status::kOk);
  ASSERT_EQ(b_->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.flags, KIWI_CAN_FLAG_ERROR);
  EXPECT_EQ(got.id, static_cast<uint32_t>(CAN_ERR_RESTARTED));
  stats = b_->stats();
  EXPECT_EQ(stats.error_frames_received, 2u);
  EXPECT_EQ(stats.bus_off_events, 1u);
  EXPECT_FALSE(stats.bus_off);
}

TEST_F(SocketCanTest, InvalidFramesAreRejectedOnSend) {
  EXPECT_EQ(a_->send(kc::makeFrame(0x100, 0, 9)), kc::Status::kInvalidFrame);
  EXPECT_EQ(a_->send(kc::makeFrame(0x800, 0, 0)), kc::Status::kInvalidFrame);
  EXPECT_EQ(a_->send(kc::makeFrame(0x20000000, KIWI_CAN_FLAG_EXTENDED, 0)), kc::Status::kInvalidFrame);
  const auto sentinel = kc::makeFrame(0x002, 0, 0);
  ASSERT_EQ(a_->send(sentinel), kc::Status::kOk);
  expectReceives(*b_, sentinel);
  expectNothingPending(*b_);
  EXPECT_EQ(a_->stats().invalid_frames_rejected, 3u);
  EXPECT_EQ(a_->stats().frames_sent, 1u);
}

TEST_F(SocketCanTest, SendBatchPutsEveryValidFrameOnTheBusInOrder) {
  // 40 frames (more than one sendmmsg of 32) with RTR and extended ones, every 7th invalid:
  // the others arrive in order, each with its own status. vcan's default txqueuelen (0)
  // never refuses a frame.
  const uint8_t payload[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  constexpr int kFrames = 40;
  std::vector<kiwi_can_frame_t> frames;
  for (int k = 0; k < kFrames; ++k) {
    if (k % 7 == 3) {
      frames.push_back(kc::makeFrame(0x100 + k, 0, 9));
    } else if (k % 5 == 1) {
      frames.push_back(kc::makeFrame(0x18DA0000 + k, KIWI_CAN_FLAG_EXTENDED, static_cast<uint8_t>(k % 9), payload));
    } else {
      // (an RTR frame carries no data bytes: dlc 0 keeps the comparison exact)
      const bool rtr = k % 4 == 0;
      frames.push_back(kc::makeFrame(0x100 + k, rtr ? KIWI_CAN_FLAG_RTR : 0, rtr ? 0 : static_cast<uint8_t>(k % 9), payload));
    }
  }
  std::vector<kc::Status> statuses(kFrames, kc::Status::kError);
  EXPECT_EQ(a_->sendBatch(frames.data(), kFrames, statuses.data()), kFrames - 6);
  for (int k = 0; k < kFrames; ++k) {
    EXPECT_EQ(statuses[k], k % 7 == 3 ? kc::Status::kInvalidFrame : kc::Status::kOk) << k;
    if (k % 7 != 3) expectReceives(*b_, frames[k]);
  }
  expectNothingPending(*b_);
  EXPECT_EQ(a_->stats().frames_sent, static_cast<uint64_t>(kFrames - 6));
  EXPECT_EQ(a_->stats().invalid_frames_rejected, 6u);
  EXPECT_EQ(a_->stats().send_errors, 0u);
}

TEST_F(SocketCanTest, FactoryOpensSocketCanByName) {
  std::string error;
  auto transport = kc::openTransport(testInterface(), &error);
  ASSERT_NE(transport, nullptr) << error;
  EXPECT_EQ(transport->describe(), "socketcan:" + testInterface());
  ASSERT_EQ(transport->send(kc::makeFrame(0x77, 0, 0)), kc::Status::kOk);
  expectReceives(*a_, kc::makeFrame(0x77, 0, 0));
}

TEST(SocketCanOpen, NonexistentAndNonCanInterfacesAreRefused) {
  std::string error;
  EXPECT_EQ(kc::openTransport("vcan9", &error), nullptr);
  EXPECT_EQ(error, "can_interface 'vcan9': no such CAN interface (No such device)");
  EXPECT_EQ(kc::openTransport("lo", &error), nullptr);
  EXPECT_EQ(error, "can_interface 'lo': not a CAN interface (link type 772, CAN is 280)");
}

TEST_F(SocketCanTest, RoundTripLatency) {
  constexpr int kRoundTrips = 500;
  std::vector<long> round_trip_us;
  round_trip_us.reserve(kRoundTrips);
  const auto frame = kc::makeFrame(0x181, 0, 8);
  for (int i = 0; i < kRoundTrips; ++i) {
    const auto start = std::chrono::steady_clock::now();
    ASSERT_EQ(a_->send(frame), kc::Status::kOk);
    kiwi_can_frame_t echoed{};
    ASSERT_EQ(b_->receive(echoed, kArrivalTimeout_us), kc::Status::kOk);
    ASSERT_EQ(b_->send(echoed), kc::Status::kOk);
    ASSERT_EQ(a_->receive(echoed, kArrivalTimeout_us), kc::Status::kOk);
    round_trip_us.push_back(
        std::chrono::duration_cast<microseconds>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(round_trip_us.begin(), round_trip_us.end());
  std::printf("socketcan %s round trip over %d frames: median %ld us, p99 %ld us\n", testInterface().c_str(),
              kRoundTrips, round_trip_us[kRoundTrips / 2], round_trip_us[kRoundTrips * 99 / 100]);
  RecordProperty("round_trip_median_us", std::to_string(round_trip_us[kRoundTrips / 2]));
}

// CAN FD on an interface with MTU 72: every FD length both ways, BRS / ESI onto canfd_frame's
// flags, classical frames alongside, a classical receive() skipping the FD ones.
TEST(SocketCanFd, FdInterfaceCarriesEveryFdLength) {
  std::string error;
  auto a = kc::SocketCanTransport::open(fdTestInterface(), &error, true);
  ASSERT_NE(a, nullptr) << error;
  auto b = kc::SocketCanTransport::open(fdTestInterface(), &error, true);
  ASSERT_NE(b, nullptr) << error;
  EXPECT_EQ(a->mtu(), static_cast<int>(CANFD_MTU));
  EXPECT_TRUE(a->carriesFd());
  EXPECT_EQ(a->fdUnavailableReason(), "");
  uint8_t bytes[64];
  for (int i = 0; i < 64; ++i) bytes[i] = static_cast<uint8_t>(0xA0 + i);
  const int lengths[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  int sent = 0;
  for (int length : lengths) {
    for (uint8_t flags : {uint8_t(kc::kFdFlagFd | kc::kFdFlagBrs), uint8_t(kc::kFdFlagFd | KIWI_CAN_FLAG_EXTENDED),
                          uint8_t(kc::kFdFlagFd | kc::kFdFlagBrs | kc::kFdFlagEsi)}) {
      const uint32_t id = (flags & KIWI_CAN_FLAG_EXTENDED) ? 0x18DA0000u + length : 0x100u + length;
      const kc::CanFdFrame frame = kc::makeFdFrame(id, flags, static_cast<uint8_t>(length), bytes);
      ASSERT_EQ(a->sendFd(frame), kc::Status::kOk) << kc::formatFdFrame(frame) << " errno " << a->stats().last_errno;
      ++sent;
      kc::CanFdFrame got;
      ASSERT_EQ(b->receiveFd(got, kArrivalTimeout_us), kc::Status::kOk);
      EXPECT_TRUE(kc::fdFramesEqual(got, frame)) << kc::formatFdFrame(got) << " vs " << kc::formatFdFrame(frame);
    }
  }
  EXPECT_EQ(a->sendFd(kc::makeFdFrame(0x100, kc::kFdFlagFd, 9, bytes)), kc::Status::kInvalidFrame);
  EXPECT_EQ(a->stats().frames_sent, static_cast<uint64_t>(sent));

  // On the wire: a raw FD socket sees canfd_frame with CANFD_BRS | CANFD_ESI and len 12.
  const int raw = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  ASSERT_GE(raw, 0);
  const int on = 1;
  ASSERT_EQ(::setsockopt(raw, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)), 0);
  timeval receive_timeout{2, 0};
  ASSERT_EQ(::setsockopt(raw, SOL_SOCKET, SO_RCVTIMEO, &receive_timeout, sizeof(receive_timeout)), 0);
  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = static_cast<int>(::if_nametoindex(fdTestInterface().c_str()));
  ASSERT_EQ(::bind(raw, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
  ASSERT_EQ(a->sendFd(kc::makeFdFrame(0x321, kc::kFdFlagFd | kc::kFdFlagBrs | kc::kFdFlagEsi, 12, bytes)), kc::Status::kOk);
  canfd_frame on_wire{};
  ASSERT_EQ(::read(raw, &on_wire, sizeof(on_wire)), static_cast<ssize_t>(CANFD_MTU));
  EXPECT_EQ(on_wire.can_id, 0x321u);
  EXPECT_EQ(on_wire.len, 12);
  EXPECT_EQ(on_wire.flags & (CANFD_BRS | CANFD_ESI), CANFD_BRS | CANFD_ESI);
  EXPECT_EQ(on_wire.data[11], 0xAB);
  ::close(raw);

  // Mixed: classical, FD, classical; b's receive() gets the classical two, skips the FD one.
  kc::CanFdFrame drained;
  ASSERT_EQ(b->receiveFd(drained, kArrivalTimeout_us), kc::Status::kOk);  // the 0x321 above
  ASSERT_EQ(a->send(kc::makeFrame(0x181, 0, 8, bytes)), kc::Status::kOk);
  ASSERT_EQ(a->sendFd(kc::makeFdFrame(0x182, kc::kFdFlagFd, 64, bytes)), kc::Status::kOk);
  ASSERT_EQ(a->send(kc::makeFrame(0x183, 0, 2, bytes)), kc::Status::kOk);
  kiwi_can_frame_t got{};
  ASSERT_EQ(b->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x181u);
  ASSERT_EQ(b->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x183u);
  EXPECT_EQ(b->stats().fd_frames_skipped, 1u);
}

// An interface with the classical MTU (16): FD frames refused, with one line naming it.
TEST(SocketCanFd, ClassicalInterfaceRefusesFdFrames) {
  const std::string name = testInterface();
  const std::string expected = "can_interface '" + name + "': no CAN FD (MTU 16, classical CAN only; FD needs MTU 72: "
                               "ip link set " + name + " mtu 72)";
  std::string error;
  EXPECT_EQ(kc::SocketCanTransport::open(name, &error, true), nullptr);
  EXPECT_EQ(error, expected);
  error.clear();
  EXPECT_EQ(kc::openTransport(name, &error, true), nullptr);
  EXPECT_EQ(error, expected);
  auto classic = kc::SocketCanTransport::open(name, &error);
  ASSERT_NE(classic, nullptr) << error;
  EXPECT_EQ(classic->mtu(), static_cast<int>(CAN_MTU));
  EXPECT_FALSE(classic->carriesFd());
  EXPECT_EQ(classic->fdUnavailableReason(), expected);
  uint8_t bytes[12] = {};
  EXPECT_EQ(classic->sendFd(kc::makeFdFrame(0x100, kc::kFdFlagFd, 12, bytes)), kc::Status::kNotSupported);
  EXPECT_EQ(classic->sendFd(kc::makeFdFrame(0x100, 0, 8, bytes)), kc::Status::kOk) << "a classical frame still goes";
  EXPECT_EQ(classic->stats().frames_sent, 1u);
}

// ScriptedTransport and InProcessBus: the transports for tests without sockets.
#include <poll.h>

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/testing/scripted_transport.h"

namespace kc = kiwi_controller::can;
using std::chrono::microseconds;

namespace {
constexpr microseconds kArrivalTimeout_us{2000000};
}

TEST(ScriptedTransport, AnswersEachExpectedFrameWithItsReplies) {
  kc::ScriptedTransport script;
  const uint8_t sdo_read[8] = {0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0};
  const uint8_t sdo_answer[8] = {0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0, 0};
  const auto heartbeat = kc::makeFrame(0x701, 0, 1, sdo_answer + 4);
  script.expectSend(kc::makeFrame(0x601, 0, 8, sdo_read), {kc::makeFrame(0x581, 0, 8, sdo_answer), heartbeat});
  script.expectSend(kc::makeFrame(0x000, 0, 2, sdo_read));  // no reply

  kiwi_can_frame_t got{};
  EXPECT_EQ(script.receive(got, microseconds(0)), kc::Status::kWouldBlock);
  pollfd descriptor{script.pollFd(), POLLIN, 0};
  EXPECT_EQ(::poll(&descriptor, 1, 0), 0);

  ASSERT_EQ(script.send(kc::makeFrame(0x601, 0, 8, sdo_read)), kc::Status::kOk);
  EXPECT_EQ(script.pendingReceives(), 2u);
  EXPECT_EQ(::poll(&descriptor, 1, 0), 1);
  ASSERT_EQ(script.receive(got, microseconds(0)), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x581u);
  EXPECT_EQ(got.dlc, 8);
  EXPECT_EQ(got.data[4], 0x37);
  EXPECT_EQ(got.data[5], 0x02);
  ASSERT_EQ(script.receive(got, microseconds(0)), kc::Status::kOk);
  EXPECT_TRUE(kc::framesEqual(got, heartbeat));
  EXPECT_EQ(::poll(&descriptor, 1, 0), 0);

  EXPECT_FALSE(script.complete());
  ASSERT_EQ(script.send(kc::makeFrame(0x000, 0, 2, sdo_read)), kc::Status::kOk);
  EXPECT_TRUE(script.complete());
  EXPECT_EQ(script.stats().frames_sent, 2u);
  EXPECT_EQ(script.stats().frames_received, 2u);
}

TEST(ScriptedTransport, RecordsMismatchedAndUnexpectedSends) {
  kc::ScriptedTransport script;
  script.expectSend(kc::makeFrame(0x100, 0, 0));
  EXPECT_EQ(script.send(kc::makeFrame(0x101, 0, 0)), kc::Status::kError);
  EXPECT_EQ(script.pendingExpectations(), 1u);  // a mismatch does not consume the step
  EXPECT_EQ(script.send(kc::makeFrame(0x100, 0, 0)), kc::Status::kOk);
  EXPECT_EQ(script.send(kc::makeFrame(0x102, KIWI_CAN_FLAG_EXTENDED, 0)), kc::Status::kError);
  EXPECT_EQ(script.send(kc::makeFrame(0x100, 0, 9)), kc::Status::kInvalidFrame);
  const auto failures = script.failures();
  ASSERT_EQ(failures.size(), 2u);
  EXPECT_EQ(failures[0], "sent 0x101 [0], script expected 0x100 [0]");
  EXPECT_EQ(failures[1], "unexpected send of 0x102 EXT [0] (script finished)");
  EXPECT_FALSE(script.complete());
  EXPECT_EQ(script.stats().send_errors, 2u);
  EXPECT_EQ(script.stats().invalid_frames_rejected, 1u);
}

TEST(ScriptedTransport, ReceiveWaitsForAnotherThreadAndTimesOut) {
  kc::ScriptedTransport script;
  kiwi_can_frame_t got{};
  EXPECT_EQ(script.receive(got, microseconds(10000)), kc::Status::kTimeout);
  std::thread injector([&] { script.injectReceive(kc::makeFrame(0x80, 0, 0)); });
  EXPECT_EQ(script.receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x80u);
  injector.join();
}

TEST(InProcessBus, EveryOtherEndpointReceivesAndTheSenderDoesNot) {
  kc::InProcessBus bus;
  auto a = bus.connect();
  auto b = bus.connect();
  auto c = bus.connect();
  const uint8_t payload[8] = {8, 7, 6, 5, 4, 3, 2, 1};
  const auto frames = {kc::makeFrame(0x7FF, 0, 8, payload), kc::makeFrame(0x1FFFFFFF, KIWI_CAN_FLAG_EXTENDED, 0),
                       kc::makeFrame(0x10, KIWI_CAN_FLAG_RTR, 2), kc::makeFrame(0x4, KIWI_CAN_FLAG_ERROR, 8, payload)};
  for (const auto& frame : frames) ASSERT_EQ(a->send(frame), kc::Status::kOk);
  for (kc::Transport* receiver : {b.get(), c.get()}) {
    for (const auto& frame : frames) {
      kiwi_can_frame_t got{};
      ASSERT_EQ(receiver->receive(got, microseconds(0)), kc::Status::kOk);
      EXPECT_TRUE(kc::framesEqual(got, frame)) << kc::formatFrame(got);
    }
    kiwi_can_frame_t none{};
    EXPECT_EQ(receiver->receive(none, microseconds(0)), kc::Status::kWouldBlock);
    EXPECT_EQ(receiver->stats().error_frames_received, 1u);
  }
  kiwi_can_frame_t none{};
  EXPECT_EQ(a->receive(none, microseconds(0)), kc::Status::kWouldBlock);
  EXPECT_EQ(a->send(kc::makeFrame(0x800, 0, 0)), kc::Status::kInvalidFrame);
  EXPECT_EQ(a->stats().frames_sent, 4u);
  EXPECT_EQ(a->stats().invalid_frames_rejected, 1u);
}

TEST(InProcessBus, FullQueueDropsAtTheReceiverAndCountsIt) {
  kc::InProcessBus bus;
  auto a = bus.connect();
  auto b = bus.connect();
  const std::size_t extra = 5;
  for (std::size_t i = 0; i < kc::InProcessBus::kQueueCapacity + extra; ++i) {
    ASSERT_EQ(a->send(kc::makeFrame(static_cast<uint32_t>(i), KIWI_CAN_FLAG_EXTENDED, 0)), kc::Status::kOk);
  }
  EXPECT_EQ(b->stats().receive_overflow_dropped, extra);
  kiwi_can_frame_t got{};
  for (std::size_t i = 0; i < kc::InProcessBus::kQueueCapacity; ++i) {
    ASSERT_EQ(b->receive(got, microseconds(0)), kc::Status::kOk);
    EXPECT_EQ(got.id, i);  // oldest kept, newest dropped, like a full socket buffer
  }
  EXPECT_EQ(b->receive(got, microseconds(0)), kc::Status::kWouldBlock);
}

TEST(InProcessBus, BlockingReceiveWakesOnSendFromAnotherThread) {
  kc::InProcessBus bus;
  auto a = bus.connect();
  auto b = bus.connect();
  std::thread sender([&] { EXPECT_EQ(a->send(kc::makeFrame(0x99, 0, 0)), kc::Status::kOk); });
  kiwi_can_frame_t got{};
  EXPECT_EQ(b->receive(got, kArrivalTimeout_us), kc::Status::kOk);
  EXPECT_EQ(got.id, 0x99u);
  sender.join();
  pollfd descriptor{b->pollFd(), POLLIN, 0};
  EXPECT_EQ(::poll(&descriptor, 1, 0), 0);
}

TEST(InProcessBus, DisconnectedEndpointNoLongerReceives) {
  kc::InProcessBus bus;
  auto a = bus.connect();
  {
    auto b = bus.connect();
    EXPECT_EQ(b->describe(), "in-process bus endpoint 2");
  }
  EXPECT_EQ(a->send(kc::makeFrame(0x1, 0, 0)), kc::Status::kOk);
  EXPECT_EQ(a->stats().frames_sent, 1u);
}

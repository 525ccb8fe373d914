// The amplifier bank on its own: configuration errors, the lock-step driver with the
// bank's own rotors and with the owner's mechanics, the bus cut, the real-time driver.
// Frames are written by hand here (kiwi_canopen.h); the master's use of the bank is in
// test/master/.
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/can/udp_bus_transport.h"
#include "kiwi_controller/loop/loop_timing.hpp"
#include "kiwi_controller/sim/amplifier_bank.hpp"
#include "kiwi_protocol/kiwi_canopen.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <thread>
#include <vector>

using namespace kiwi_controller;
using sim::AmplifierBank;
using sim::AmplifierBankConfig;

namespace {

// A bus with the bank's endpoint and the test's.
struct Bench {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> bank_end = bus.connect();
  std::unique_ptr<can::Transport> test_end = bus.connect();
  std::unique_ptr<AmplifierBank> bank;
  explicit Bench(const AmplifierBankConfig& config) {
    std::string error;
    bank = AmplifierBank::create(config, bank_end.get(), &error);
    EXPECT_TRUE(bank) << error;
  }
  void send(const kiwi_can_frame_t& f) { ASSERT_EQ(test_end->send(f), can::Status::kOk); }
  void nmtStart(std::uint8_t node) {
    kiwi_can_frame_t f;
    kiwi_co_nmt_encode(&f, KIWI_CO_NMT_START, node);
    send(f);
  }
  void rpdo1(std::uint8_t node, std::uint16_t controlword, std::int32_t target_mrad_s) {
    kiwi_co_rpdo1_t p{controlword, target_mrad_s, KIWI_CO_MODE_CSV};
    kiwi_can_frame_t f;
    kiwi_co_rpdo1_encode(&f, node, &p);
    send(f);
  }
  // One period of a master: RPDO1 to every amplifier, then the bank's control period.
  void cycle(std::uint16_t controlword, std::int32_t target_mrad_s) {
    for (int i = 0; i < bank->size(); ++i) rpdo1(bank->amplifierConfig(i).node_id, controlword, target_mrad_s);
    bank->step();
  }
  void enable() {
    for (int i = 0; i < bank->size(); ++i) nmtStart(bank->amplifierConfig(i).node_id);
    for (std::uint16_t cw : {KIWI_CW_CMD_SHUTDOWN, KIWI_CW_CMD_SWITCH_ON, KIWI_CW_CMD_ENABLE_OPERATION}) cycle(cw, 0);
  }
  std::vector<kiwi_can_frame_t> received() {
    std::vector<kiwi_can_frame_t> out;
    kiwi_can_frame_t f;
    while (test_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) out.push_back(f);
    return out;
  }
};

int countId(const std::vector<kiwi_can_frame_t>& frames, std::uint32_t id) {
  int n = 0;
  for (const auto& f : frames) n += f.id == id;
  return n;
}

}  // namespace

TEST(AmplifierBankConfig, RejectsEachBadFieldWithItsOwnMessage) {
  struct Case {
    const char* name;
    std::function<void(AmplifierBankConfig&)> edit;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"none", [](AmplifierBankConfig& c) { c.amplifiers.clear(); }, "amplifiers: at least one amplifier needed"},
      {"pwm", [](AmplifierBankConfig& c) { c.amplifiers[1].pwm_rate_hz = 20500; },
       "amplifiers[1].pwm_rate_hz: 20500 is not a multiple of control_rate_hz 1000"},
      {"rates differ", [](AmplifierBankConfig& c) { c.amplifiers[2].pwm_rate_hz = 10000; },
       "amplifiers[2]: control and PWM rates differ from amplifiers[0]'s (one bank steps them together)"},
      {"node twice", [](AmplifierBankConfig& c) { c.amplifiers[2].node_id = 1; }, "amplifiers[2].node_id: 1 used twice"},
      {"R", [](AmplifierBankConfig& c) { c.motor.resistance_ohm = 0; }, "motor.resistance_ohm: must be > 0"},
      {"L", [](AmplifierBankConfig& c) { c.motor.inductance_H = NAN; }, "motor.inductance_H: must be > 0"},
      {"gear", [](AmplifierBankConfig& c) { c.motor.gear_ratio = -1; }, "motor.gear_ratio: must be > 0"},
      {"R_int", [](AmplifierBankConfig& c) { c.battery_internal_resistance_ohm = -0.1; },
       "battery_internal_resistance_ohm: must be >= 0"},
      {"J", [](AmplifierBankConfig& c) { c.rotor.inertia_kg_m2 = 0; }, "rotor.inertia_kg_m2: must be > 0"},
  };
  for (const auto& c : cases) {
    AmplifierBankConfig config = sim::firmwareReferenceBank(3);
    c.edit(config);
    EXPECT_EQ(sim::validate(config), c.expected) << c.name;
    std::string error;
    EXPECT_EQ(AmplifierBank::create(config, nullptr, &error), nullptr) << c.name;
    EXPECT_EQ(error, c.expected) << c.name;
  }
  EXPECT_EQ(sim::validate(sim::firmwareReferenceBank(3)), "");
  // What only the firmware checks: a current limit of 0 A.
  AmplifierBankConfig config = sim::firmwareReferenceBank(3);
  config.amplifiers[1].current_limit_A = 0.0f;
  std::string error;
  EXPECT_EQ(AmplifierBank::create(config, nullptr, &error), nullptr);
  EXPECT_EQ(error, "the firmware rejected the configuration of amplifier 2 (node 2; kiwi_servo_init returned -6)");
}

TEST(AmplifierBank, EncoderCountsAreTheFlooredAngleWrappedTo32Bits) {
  EXPECT_EQ(sim::encoderCounts(2.0 * M_PI, 4096.0), 4096u);
  EXPECT_EQ(sim::encoderCounts(-1e-9, 4096.0), 0xFFFFFFFFu);  // just below 0: −1
  EXPECT_EQ(sim::encoderCounts(2.0 * M_PI * 1048576.0 + 1e-3, 4096.0), 0u);  // 2^32 counts wrap to 0
}

TEST(AmplifierBank, LockStepReferenceAmplifiersBootEnableAndFollowAVelocityTarget) {
  Bench b(sim::firmwareReferenceBank(3));
  // Boot-up heartbeats on creation, one per node.
  std::vector<kiwi_can_frame_t> frames = b.received();
  for (std::uint32_t node = 1; node <= 3; ++node) EXPECT_EQ(countId(frames, KIWI_CO_COB_HEARTBEAT + node), 1) << node;
  b.enable();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(kiwi_servo_drive_state(&b.bank->amplifier(i)), KIWI_CO402_OPERATION_ENABLED);
  // 200 rad/s for 0.5 s: the rotors (3e-5 kg m², no gear) get there well within it.
  for (int k = 0; k < 500; ++k) b.cycle(KIWI_CW_CMD_ENABLE_OPERATION, 200000);
  EXPECT_EQ(b.bank->timeNs(), 503 * 1000000LL);  // one millisecond per step
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    EXPECT_NEAR(b.bank->wheelSpeed_rad_s(i), 200.0, 2.0);
    EXPECT_EQ(b.bank->encoderCounts(i), sim::encoderCounts(b.bank->wheelAngle_rad(i), 4096.0));
    // Steady state: the current carries the viscous torque B ω / kφ (6.7 mA) within the
    // velocity loop's ripple; the stiff bus stays at 24 V.
    EXPECT_NEAR(b.bank->motor(i).current_A, 1e-6 * 200.0 / 0.03, 0.05);
    EXPECT_TRUE(b.bank->motor(i).bridge_enabled);
  }
  EXPECT_EQ(b.bank->busVoltageV(), 24.0);
  EXPECT_EQ(b.bank->framesRefused(), 0u);
  EXPECT_GT(b.bank->framesSent(), 0u);
}

TEST(AmplifierBank, OwnerMechanicsGetTheGearTimesKphiTimesTheMeanCurrent) {
  AmplifierBankConfig config = sim::firmwareReferenceBank(1);
  config.own_rotors = false;
  config.motor.gear_ratio = 2.0;
  Bench b(config);
  b.enable();
  // Held at standstill by the owner, a target the motor cannot reach saturates the
  // current loop at the 5 A limit: the wheel gets 2 · 0.03 · 5 = 0.3 N m.
  for (int k = 0; k < 200; ++k) {
    b.bank->setWheelMotion(0, 0.0, 0.0);
    b.cycle(KIWI_CW_CMD_ENABLE_OPERATION, 100000);
  }
  EXPECT_NEAR(b.bank->motor(0).current_A, 5.0, 0.1);
  EXPECT_NEAR(b.bank->wheelTorque_Nm(0), 0.3, 0.006);
  EXPECT_EQ(b.bank->wheelSpeed_rad_s(0), 0.0);  // the owner's, untouched
  // The encoder counts the motor side: a wheel turn is gear × 4096 increments.
  b.bank->setWheelMotion(0, 2.0 * M_PI, 0.0);
  EXPECT_EQ(b.bank->encoderCounts(0), 8192u);
}

TEST(AmplifierBank, ADisconnectedAmplifierNeitherHearsNorIsHeard) {
  Bench b(sim::firmwareReferenceBank(2));
  b.received();
  b.bank->setConnected(1, false);
  b.enable();
  b.cycle(KIWI_CW_CMD_ENABLE_OPERATION, 0);
  EXPECT_EQ(kiwi_servo_nmt_state(&b.bank->amplifier(0)), KIWI_CO_NMT_STATE_OPERATIONAL);
  EXPECT_EQ(kiwi_servo_nmt_state(&b.bank->amplifier(1)), KIWI_CO_NMT_STATE_PRE_OPERATIONAL);  // never heard NMT
  // 100 ms: node 1's heartbeat comes through, node 2's does not (lost, and counted).
  for (int k = 0; k < 100; ++k) b.bank->step();
  const std::vector<kiwi_can_frame_t> frames = b.received();
  EXPECT_GE(countId(frames, KIWI_CO_COB_HEARTBEAT + 1), 1);
  EXPECT_EQ(countId(frames, KIWI_CO_COB_HEARTBEAT + 2), 0);
  EXPECT_GE(b.bank->faultCounters().frames_silenced, 1u);
  // Reconnected: it hears the NMT start.
  b.bank->setConnected(1, true);
  b.nmtStart(2);
  b.bank->step();
  EXPECT_EQ(kiwi_servo_nmt_state(&b.bank->amplifier(1)), KIWI_CO_NMT_STATE_OPERATIONAL);
}

TEST(RealtimeAmplifierBank, StepsAtTheControlRateOnItsOwnThread) {
  can::InProcessBus bus;
  auto listener = bus.connect();
  std::string error;
  const double start_s = master::monotonicNow_s();
  auto amps = sim::RealtimeAmplifierBank::start(sim::firmwareReferenceBank(3), bus.connect(), &error);
  ASSERT_TRUE(amps) << error;
  // Boot-up, then a heartbeat every 100 ms per node: in 0.55 s of wall time, 1 + 5 each.
  std::this_thread::sleep_for(std::chrono::milliseconds(550));
  std::int64_t bank_ns = 0;
  amps->with([&](sim::AmplifierBank& bank) { bank_ns = bank.timeNs(); });
  const double wall_s = master::monotonicNow_s() - start_s;
  int heartbeats[3] = {0, 0, 0};
  kiwi_can_frame_t f;
  while (listener->receive(f, std::chrono::microseconds(0)) == can::Status::kOk)
    if (f.id > KIWI_CO_COB_HEARTBEAT && f.id <= KIWI_CO_COB_HEARTBEAT + 3) ++heartbeats[f.id - KIWI_CO_COB_HEARTBEAT - 1];
  // The bank's clock counts steps: never ahead of the wall clock; behind only by periods
  // a loaded machine made it skip (a 2-core CI box: loose).
  EXPECT_LE(bank_ns * 1e-9, wall_s + 1e-3);
  EXPECT_GE(bank_ns * 1e-9, 0.4);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(heartbeats[i], 5) << i;
    EXPECT_LE(heartbeats[i], 7) << i;
  }
  EXPECT_EQ(amps->transport().stats().send_errors, 0u);
}

// Frames that arrive together on the UDP bus are read by one recvmmsg: the second is held by
// the transport, not the socket. tryReceive() must still hand out every one (a poll() of the
// descriptor first left an SDO request that came right after an NMT command waiting for the
// next datagram: the canopen conformance test's lost SDO answers).
TEST(TryReceive, DrainsFramesTheUdpBusAlreadyRead) {
  std::string error;
  auto sender = can::UdpBusTransport::open("udp://239.255.0.1:30571", &error);
  ASSERT_TRUE(sender) << error;
  auto receiver = can::UdpBusTransport::open("udp://239.255.0.1:30571", &error);
  ASSERT_TRUE(receiver) << error;
  for (std::uint32_t id : {0x000u, 0x601u, 0x602u}) ASSERT_EQ(sender->send(can::makeFrame(id, 0, 2)), can::Status::kOk);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // all three are in the socket
  std::vector<std::uint32_t> ids;
  kiwi_can_frame_t frame;
  while (sim::tryReceive(*receiver, frame)) ids.push_back(frame.id);
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x000u, 0x601u, 0x602u}));
  EXPECT_FALSE(sim::tryReceive(*receiver, frame));
}

// CanMaster against three firmware amplifiers on an InProcessBus (lockstep, 1 kHz).
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/loop/loop_timing.hpp"
#include "support/amplifier_rig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

using namespace kiwi_controller;
using namespace kiwi_controller::master;

namespace {

struct SpiedFrame {
  double time_s;
  kiwi_can_frame_t frame;
};

// Master, spy and three amplifiers on one in-process bus.
struct Bench {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> master_end = bus.connect();
  std::unique_ptr<can::Transport> spy_end = bus.connect();
  std::unique_ptr<can::Transport> injector_end = bus.connect();
  std::unique_ptr<can::Transport> amplifiers_end = bus.connect();
  std::unique_ptr<sim::AmplifierBank> rig;
  std::unique_ptr<CanMaster> master;
  std::vector<SpiedFrame> spied;
  double now_s = 0.0;
  double refs[3] = {0, 0, 0};
  const WheelForceCommand* forces = nullptr;  ///< sent with each cycle when set

  explicit Bench(const MasterConfig& config = kiwi_test::rigMasterConfig()) {
    rig = kiwi_test::rigAmplifiers(*amplifiers_end);
    EXPECT_EQ(validate(config), "");
    master = std::make_unique<CanMaster>(config, *master_end);
  }
  // One 1 ms cycle: master reads, sends; the amplifiers tick; the spy records.
  void cycle() {
    master->poll(now_s);
    master->sendCycle(now_s, refs, true, forces);
    rig->step();
    kiwi_can_frame_t f;
    while (spy_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) spied.push_back({now_s, f});
    now_s += 0.001;
  }
  void run(double seconds) {
    const int n = static_cast<int>(std::lround(seconds / 0.001));
    for (int k = 0; k < n; ++k) cycle();
  }
  bool runUntil(double max_seconds, const std::function<bool()>& done) {
    const int n = static_cast<int>(std::lround(max_seconds / 0.001));
    for (int k = 0; k < n; ++k) {
      cycle();
      if (done()) return true;
    }
    return false;
  }
};

std::vector<uint16_t> distinctControlwords(const std::vector<SpiedFrame>& frames, uint8_t node) {
  std::vector<uint16_t> out;
  for (const auto& s : frames) {
    kiwi_co_rpdo1_t p;
    if (kiwi_co_rpdo1_decode(&s.frame, node, &p) != KIWI_CO_OK) continue;
    if (out.empty() || out.back() != p.controlword) out.push_back(p.controlword);
  }
  return out;
}

}  // namespace

TEST(WheelScaling, ConvertsRimSpeedAndEncoderToWireUnits) {
  WheelScaling s;
  s.wheel_radius_m = 0.05;
  s.gear_ratio = 20.0;
  s.encoder_counts_per_rev = 4096;
  EXPECT_DOUBLE_EQ(s.rimSpeedToMotorMradPerS(0.5), 200000.0);   // 0.5/0.05·20 = 200 rad/s
  EXPECT_DOUBLE_EQ(s.motorDradPerSToRimSpeed(2000), 0.5);       // 200.0 rad/s at the motor
  EXPECT_NEAR(s.incrementsToWheelRad(4096 * 20), 2 * M_PI, 1e-12);  // one wheel turn
  s.direction = -1.0;
  EXPECT_DOUBLE_EQ(s.rimSpeedToMotorMradPerS(0.5), -200000.0);
}

TEST(MasterConfig, RejectsEachBadFieldWithItsOwnMessage) {
  struct Case {
    const char* name;
    std::function<void(MasterConfig&)> edit;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"no nodes", [](MasterConfig& c) { c.node_ids.clear(); c.scaling.clear(); },
       "node_ids: must list one node id per wheel"},
      {"node 0", [](MasterConfig& c) { c.node_ids[1] = 0; }, "node_ids[1]: 0 outside 1..127"},
      {"node 128", [](MasterConfig& c) { c.node_ids[2] = 128; }, "node_ids[2]: 128 outside 1..127"},
      {"duplicate", [](MasterConfig& c) { c.node_ids[2] = 1; }, "node_ids[2]: 1 used twice"},
      {"radius", [](MasterConfig& c) { c.scaling[0].wheel_radius_m = 0; }, "scaling[0].wheel_radius_m: must be > 0"},
      {"gear", [](MasterConfig& c) { c.scaling[1].gear_ratio = -2; }, "scaling[1].gear_ratio: must be > 0"},
      {"counts", [](MasterConfig& c) { c.scaling[2].encoder_counts_per_rev = 0; },
       "scaling[2].encoder_counts_per_rev: must be an integer >= 1 (got 0)"},
      {"heartbeat", [](MasterConfig& c) { c.heartbeat_timeout_s = 0; }, "heartbeat_timeout_s: must be within 0.01..10 s (got 0)"},
      {"reset retry", [](MasterConfig& c) { c.fault_reset_retry_s = NAN; }, "fault_reset_retry_s: must be within 0.01..10 s (got nan)"},
  };
  for (const auto& c : cases) {
    MasterConfig config = kiwi_test::rigMasterConfig();
    c.edit(config);
    EXPECT_EQ(validate(config), c.expected) << c.name;
  }
  EXPECT_EQ(validate(kiwi_test::rigMasterConfig()), "");
}

TEST(CanMaster, StartsEveryDriveWithNmtAndTheCia402EnableSequence) {
  Bench b;
  ASSERT_TRUE(b.runUntil(0.1, [&] { return b.master->allOperational(); }));
  // Operational within a few SYNCs: NMT start, then Shutdown → Switch on → Enable.
  EXPECT_LT(b.now_s, 0.010);
  // The first frames: one NMT start per node, each "0x000 [2] 01 0n".
  int nmt_seen = 0;
  for (const auto& s : b.spied) {
    kiwi_co_nmt_t nmt;
    if (kiwi_co_nmt_decode(&s.frame, &nmt) != KIWI_CO_OK) continue;
    EXPECT_EQ(nmt.command, KIWI_CO_NMT_START);
    EXPECT_EQ(nmt.node_id, nmt_seen + 1);
    EXPECT_EQ(s.time_s, 0.0);
    ++nmt_seen;
  }
  EXPECT_EQ(nmt_seen, 3);  // and no NMT after the drives answered
  for (uint8_t node = 1; node <= 3; ++node) {
    const std::vector<uint16_t> sequence = distinctControlwords(b.spied, node);
    const std::vector<uint16_t> expected = {KIWI_CW_CMD_SHUTDOWN, KIWI_CW_CMD_SWITCH_ON,
                                            KIWI_CW_CMD_ENABLE_OPERATION};
    EXPECT_EQ(sequence, expected) << "node " << int(node);
    EXPECT_EQ(kiwi_servo_drive_state(&b.rig->amplifier(node - 1)), KIWI_CO402_OPERATION_ENABLED);
    EXPECT_EQ(b.master->wheel(node - 1).statusword & KIWI_SW_STATE_MASK, 0x27);
    EXPECT_EQ(b.master->wheel(node - 1).nmt_state == KIWI_CO_NMT_STATE_OPERATIONAL ||
                  b.master->wheel(node - 1).tpdo1_count > 0,
              true);
  }
  EXPECT_GT(b.master->operationalSince_s(), 0.0);
}

TEST(CanMaster, SendsOneSyncPerCycleAfterTheWheelReferences) {
  Bench b;
  b.run(1.0);
  int syncs = 0;
  std::vector<double> sync_times;
  // Within one cycle the three RPDO1s precede the SYNC.
  for (std::size_t k = 0; k < b.spied.size(); ++k) {
    const auto& f = b.spied[k].frame;
    if (f.id != KIWI_CO_COB_SYNC) continue;
    ++syncs;
    sync_times.push_back(b.spied[k].time_s);
    ASSERT_GE(k, 3u);
    for (int j = 1; j <= 3; ++j) EXPECT_EQ(b.spied[k - j].frame.id, KIWI_CO_COB_RPDO1 + 4u - j);
    EXPECT_EQ(f.dlc, 0);
  }
  EXPECT_EQ(syncs, 1000);
  EXPECT_EQ(b.master->txCounters().sync, 1000u);
  for (std::size_t k = 1; k < sync_times.size(); ++k) EXPECT_NEAR(sync_times[k] - sync_times[k - 1], 0.001, 1e-9);
}

namespace {

// Forwards to the bus and counts how the master calls it; refuses every frame while `refuse`.
class CountingTransport final : public can::Transport {
 public:
  explicit CountingTransport(can::Transport& inner) : inner_(inner) {}
  can::Status send(const kiwi_can_frame_t& frame) override {
    ++single_sends;
    return refuse ? can::Status::kNoBufferSpace : inner_.send(frame);
  }
  can::Status receive(kiwi_can_frame_t& out, std::chrono::microseconds timeout) override {
    ++single_receives;
    return inner_.receive(out, timeout);
  }
  int sendBatch(const kiwi_can_frame_t* frames, int count, can::Status* statuses) override {
    ++batches;
    last_batch.assign(frames, frames + count);
    if (!refuse) return inner_.sendBatch(frames, count, statuses);
    for (int i = 0; i < count; ++i) statuses[i] = i == 0 ? can::Status::kOk : can::Status::kNoBufferSpace;
    return 1;
  }
  int receiveBatch(kiwi_can_frame_t* out, int capacity) override {
    ++receive_batches;
    return inner_.receiveBatch(out, capacity);
  }
  int pollFd() const override { return -1; }
  std::string describe() const override { return "counting"; }

  int single_sends = 0, single_receives = 0, batches = 0, receive_batches = 0;
  bool refuse = false;
  std::vector<kiwi_can_frame_t> last_batch;

 private:
  can::Transport& inner_;
};

}  // namespace

TEST(CanMaster, SendsEachCyclesFramesAsOneBatchEndingWithTheSync) {
  can::InProcessBus bus;
  auto master_end = bus.connect();
  auto amplifiers_end = bus.connect();
  auto rig = kiwi_test::rigAmplifiers(*amplifiers_end);
  CountingTransport counting(*master_end);
  CanMaster master(kiwi_test::rigMasterConfig(), counting);
  const double refs[3] = {0.1, -0.2, 0.1};
  double now_s = 0.0;
  auto cycle = [&] {
    master.poll(now_s);
    master.sendCycle(now_s, refs, true);
    rig->step();
    now_s += 0.001;
  };
  for (int k = 0; k < 300 && !master.allOperational(); ++k) cycle();
  ASSERT_TRUE(master.allOperational());
  const int batches_before = counting.batches, receive_batches_before = counting.receive_batches;
  for (int k = 0; k < 100; ++k) {
    cycle();
    // Driving: the three RPDO1s, then the SYNC, in one call.
    ASSERT_EQ(counting.last_batch.size(), 4u);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(counting.last_batch[i].id, KIWI_CO_COB_RPDO1 + 1u + i);
    EXPECT_EQ(counting.last_batch[3].id, KIWI_CO_COB_SYNC);
  }
  EXPECT_EQ(counting.batches - batches_before, 100);
  // One receive batch per poll: a cycle's feedback (6 frames and heartbeats) fits one.
  EXPECT_EQ(counting.receive_batches - receive_batches_before, 100);
  EXPECT_EQ(counting.single_sends, 0);
  EXPECT_EQ(counting.single_receives, 0);
  EXPECT_EQ(master.txCounters().send_errors, 0u);
  // Refused frames of a batch are counted one by one, and the cycle counts as failed.
  counting.refuse = true;
  cycle();
  EXPECT_EQ(master.txCounters().send_errors, 3u);  // all but the first of the four
  EXPECT_EQ(master.txCounters().consecutive_error_cycles, 1);
  cycle();
  EXPECT_EQ(master.txCounters().send_errors, 6u);
  EXPECT_EQ(master.txCounters().consecutive_error_cycles, 2);
  counting.refuse = false;
  cycle();
  EXPECT_EQ(master.txCounters().consecutive_error_cycles, 0);
}

TEST(CanMaster, SyncPeriodOnTheWallClockMatchesTheControlRate) {
  // The master alone on a bus, paced by PeriodicSchedule at 100 Hz for 0.5 s; a
  // listener thread timestamps the SYNC frames.
  can::InProcessBus bus;
  auto master_end = bus.connect();
  auto spy = bus.connect();
  CanMaster master(kiwi_test::rigMasterConfig(), *master_end);
  std::vector<double> times;
  std::atomic<bool> stop{false};
  std::thread listener([&] {
    kiwi_can_frame_t f;
    while (!stop)
      if (spy->receive(f, std::chrono::milliseconds(20)) == can::Status::kOk && f.id == KIWI_CO_COB_SYNC)
        times.push_back(monotonicNow_s());
  });
  PeriodicSchedule schedule(0.01);
  const double refs[3] = {0, 0, 0};
  for (int k = 0; k < 50; ++k) {
    const double t = schedule.waitNext();
    master.poll(t);
    master.sendCycle(t, refs);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the last SYNC is read
  stop = true;
  listener.join();
  ASSERT_EQ(times.size(), 50u);
  const double mean_period = (times.back() - times.front()) / 49.0;
  EXPECT_NEAR(mean_period, 0.010, 0.0002);
}

TEST(CanMaster, SendsTheReferencesAndDecodesTheWheelsFeedback) {
  Bench b;
  ASSERT_TRUE(b.runUntil(0.1, [&] { return b.master->allOperational(); }));
  b.refs[0] = 0.5;
  b.refs[1] = -0.25;
  b.refs[2] = 0.0;
  b.run(0.5);
  // RPDO1 target velocity: rim 0.5 m/s / 0.05 m · 20 = 200 rad/s = 200000 mrad/s.
  EXPECT_EQ(b.master->wheel(0).target_mrad_s_sent, 200000);
  EXPECT_EQ(b.master->wheel(1).target_mrad_s_sent, -100000);
  EXPECT_EQ(b.master->wheel(2).target_mrad_s_sent, 0);
  kiwi_co_rpdo1_t last{};
  for (const auto& s : b.spied) kiwi_co_rpdo1_decode(&s.frame, 1, &last);
  EXPECT_EQ(last.target_velocity_mrad_s, 200000);
  EXPECT_EQ(last.controlword, KIWI_CW_CMD_ENABLE_OPERATION);
  EXPECT_EQ(last.mode_of_operation, KIWI_CO_MODE_CSV);
  // The firmware's velocity loop settles; TPDO1 says so (0.1 rad/s resolution = 0.25 mm/s).
  EXPECT_NEAR(b.master->wheel(0).rim_speed_mps, 0.5, 0.01);
  EXPECT_NEAR(b.master->wheel(1).rim_speed_mps, -0.25, 0.01);
  EXPECT_NEAR(b.master->wheel(2).rim_speed_mps, 0.0, 0.01);
  // Position: the wheel angle equals the motor angle / gear, less the feedback's age. The
  // bank hands a period's frames over before its control tick, so the SYNC's TPDO1 carries
  // the tick of the period before, and the master reads it a cycle later: 3 ms at 10 rad/s
  // = 0.03 rad (as in the simulator, test/sim/test_firmware_in_loop.cpp).
  const double motor_angle = b.rig->wheelAngle_rad(0);  // the reference motor has no gear
  EXPECT_NEAR(b.master->wheel(0).position_rad, motor_angle / kiwi_test::kRigGearRatio - 0.03, 0.003);
  // TPDO2: bus voltage 24 V, no fault bits.
  EXPECT_NEAR(b.master->wheel(0).bus_voltage_V, 24.0, 0.01);
  EXPECT_EQ(b.master->wheel(0).fault_bits, 0);
  EXPECT_EQ(b.master->rxCounters().ignored(), 0u);
}

TEST(CanMaster, MissingHeartbeatIsAFaultAndRecoversAfterFaultReset) {
  Bench b;
  ASSERT_TRUE(b.runUntil(0.1, [&] { return b.master->allOperational(); }));
  b.run(0.2);
  b.rig->setConnected(1, false);
  const double cut_s = b.now_s;
  const double last_heartbeat_s = b.master->wheel(1).heartbeat_time_s;
  ASSERT_TRUE(b.runUntil(1.0, [&] { return b.master->anyFault(); }));
  // Declared once the last heartbeat is older than 0.3 s — not earlier, and within a cycle.
  EXPECT_GT(b.now_s - 0.001 - last_heartbeat_s, 0.3);
  EXPECT_LE(b.now_s - 0.001 - last_heartbeat_s, 0.302);
  EXPECT_LE(b.now_s - cut_s, 0.302 + 0.1);
  EXPECT_EQ(b.master->wheel(1).faults & kFaultHeartbeatLost, kFaultHeartbeatLost);
  EXPECT_EQ(b.master->wheel(0).faults, kFaultNone);
  EXPECT_EQ(b.master->wheel(2).faults, kFaultNone);
  std::string why;
  b.master->describeFault(why);
  EXPECT_NE(why.find("wheel 2 (node 2): heartbeat lost"), std::string::npos) << why;
  // The amplifier itself latched its RPDO timeout meanwhile (no references for > 100 ms):
  // its fault reaction ramps the wheel to standstill and holds it 200 ms (Fault reaction
  // active), then opens the bridge (Fault).
  ASSERT_TRUE(b.runUntil(0.5, [&] { return kiwi_servo_drive_state(&b.rig->amplifier(1)) == KIWI_CO402_FAULT; }));
  // Not before the watchdog (0.1 s) and the hold (0.2 s); the ramp from 0 rad/s is empty.
  EXPECT_GE(b.now_s - cut_s, 0.1 + 0.2);
  EXPECT_LE(b.now_s - cut_s, 0.1 + 0.2 + 0.005);
  EXPECT_EQ(kiwi_servo_fault_bits(&b.rig->amplifier(1)), KIWI_FAULT_CAN_TIMEOUT);
  b.rig->setConnected(1, true);
  ASSERT_TRUE(b.runUntil(2.0, [&] { return b.master->allOperational(); }));
  EXPECT_GE(b.master->wheel(1).fault_resets_sent, 1u);
  EXPECT_EQ(b.master->wheel(1).fault_bits, 0);
  EXPECT_EQ(b.master->wheel(1).emcy_active, false);
  EXPECT_EQ(kiwi_servo_drive_state(&b.rig->amplifier(1)), KIWI_CO402_OPERATION_ENABLED);
}

TEST(CanMaster, EmcyIsAFaultUntilTheAmplifierAcceptsTheFaultReset) {
  Bench b;
  ASSERT_TRUE(b.runUntil(0.1, [&] { return b.master->allOperational(); }));
  b.run(0.05);
  // Over-current on amplifier 3: the sensor reads 10 A (trip at 8 A).
  b.rig->overrideCurrentSensor(2, 10.0f);
  ASSERT_TRUE(b.runUntil(0.05, [&] { return b.master->anyFault(); }));
  const WheelFeedback& w = b.master->wheel(2);
  EXPECT_EQ(w.last_emcy_code, KIWI_CO_EMCY_OVERCURRENT);
  EXPECT_EQ(w.fault_bits, KIWI_FAULT_OVERCURRENT);
  EXPECT_TRUE(w.faults & kFaultEmcy);
  // While the cause persists, the resets are refused and the fault stays.
  b.run(0.5);
  EXPECT_TRUE(b.master->anyFault());
  EXPECT_GE(w.fault_resets_sent, 2u);
  EXPECT_EQ(kiwi_servo_drive_state(&b.rig->amplifier(2)), KIWI_CO402_FAULT);
  // Each reset is a single cycle with bit 7 high between cycles with it low (an edge).
  int highs = 0;
  uint16_t previous = 0;
  for (const auto& s : b.spied) {
    kiwi_co_rpdo1_t p;
    if (kiwi_co_rpdo1_decode(&s.frame, 3, &p) != KIWI_CO_OK) continue;
    if (p.controlword == KIWI_CW_CMD_FAULT_RESET) {
      ++highs;
      EXPECT_NE(previous, KIWI_CW_CMD_FAULT_RESET);
    }
    previous = p.controlword;
  }
  EXPECT_EQ(highs, static_cast<int>(w.fault_resets_sent));
  // Cause gone: the next reset is accepted, EMCY 0x0000 arrives, the drive re-enables.
  b.rig->releaseCurrentSensor(2);
  ASSERT_TRUE(b.runUntil(0.5, [&] { return b.master->allOperational(); }));
  EXPECT_EQ(w.last_emcy_code, KIWI_CO_EMCY_NO_ERROR);
  EXPECT_EQ(w.faults, kFaultNone);
  EXPECT_EQ(kiwi_servo_drive_state(&b.rig->amplifier(2)), KIWI_CO402_OPERATION_ENABLED);
}

TEST(CanMaster, IgnoresAndCountsBadFrames) {
  Bench b;
  ASSERT_TRUE(b.runUntil(0.1, [&] { return b.master->allOperational(); }));
  b.run(0.02);
  const RxCounters before = b.master->rxCounters();
  const WheelFeedback wheel1 = b.master->wheel(0);
  const uint8_t tpdo1_data[8] = {0xFF, 0xFF, 0xFF, 0x7F, 0x10, 0x27, 0x08, 0x00};  // Fault statusword
  // Extended and RTR frames with a TPDO1 id, a TPDO1 of wrong length, a heartbeat with
  // an invalid state, a TPDO1 from node 5 (not ours), a stranger id.
  b.injector_end->send(can::makeFrame(0x181, KIWI_CAN_FLAG_EXTENDED, 8, tpdo1_data));
  b.injector_end->send(can::makeFrame(0x181, KIWI_CAN_FLAG_RTR, 0));
  b.injector_end->send(can::makeFrame(0x181, 0, 5, tpdo1_data));
  const uint8_t bad_state = 0x42;
  b.injector_end->send(can::makeFrame(0x701, 0, 1, &bad_state));
  b.injector_end->send(can::makeFrame(0x185, 0, 8, tpdo1_data));
  b.injector_end->send(can::makeFrame(0x123, 0, 8, tpdo1_data));
  b.master->poll(b.now_s);
  const RxCounters& after = b.master->rxCounters();
  EXPECT_EQ(after.bad_flags - before.bad_flags, 2u);
  EXPECT_EQ(after.bad_dlc - before.bad_dlc, 1u);
  EXPECT_EQ(after.bad_value - before.bad_value, 1u);
  EXPECT_EQ(after.unknown_id - before.unknown_id, 2u);
  EXPECT_EQ(after.ignored() - before.ignored(), 6u);
  // None of them changed the state: no fault, same position and statusword.
  EXPECT_FALSE(b.master->anyFault());
  EXPECT_EQ(b.master->wheel(0).statusword, wheel1.statusword);
  EXPECT_EQ(b.master->wheel(0).nmt_state, wheel1.nmt_state);
  b.run(0.05);
  EXPECT_TRUE(b.master->allOperational());
}

TEST(CanMaster, ParksTheDrivesInSwitchedOnWhenDrivingIsDisabled) {
  Bench b;
  ASSERT_TRUE(b.runUntil(0.1, [&] { return b.master->allOperational(); }));
  const double refs[3] = {0.3, 0.3, 0.3};
  for (int k = 0; k < 20; ++k) {
    b.master->poll(b.now_s);
    b.master->sendCycle(b.now_s, refs, false);
    b.rig->step();
    b.now_s += 0.001;
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(kiwi_servo_drive_state(&b.rig->amplifier(i)), KIWI_CO402_SWITCHED_ON);
    EXPECT_EQ(b.master->wheel(i).target_mrad_s_sent, 0);
  }
  EXPECT_EQ(b.master->busState(), BusState::kStarting);
}

TEST(CanMaster, SendsMotorShaftTargetsUnscaledAndDecodesTheRawFeedback) {
  // The rig's scaling (r 0.05 m, gear 20) must not touch these: 0x60FF is the motor's
  // velocity in mrad/s as given; wheel 2 is mounted reversed, which changes only its rim
  // reference.
  MasterConfig config = kiwi_test::rigMasterConfig();
  config.scaling[1].direction = -1.0;
  Bench b(config);
  ASSERT_TRUE(b.runUntil(0.1, [&] { return b.master->allOperational(); }));
  const double targets_rad_s[3] = {123.4567, -50.0, NAN};
  kiwi_can_frame_t f;
  for (int k = 0; k < 300; ++k) {
    b.master->poll(b.now_s);
    b.master->sendCycleMotorTargets(b.now_s, targets_rad_s);
    b.rig->step();
    while (b.spy_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) b.spied.push_back({b.now_s, f});
    b.now_s += 0.001;
  }
  kiwi_co_rpdo1_t last[3]{};
  for (const auto& s : b.spied)
    for (uint8_t node = 1; node <= 3; ++node) kiwi_co_rpdo1_decode(&s.frame, node, &last[node - 1]);
  EXPECT_EQ(last[0].target_velocity_mrad_s, 123457);
  EXPECT_EQ(last[1].target_velocity_mrad_s, -50000);
  EXPECT_EQ(last[2].target_velocity_mrad_s, 0);  // not finite: standstill
  EXPECT_EQ(b.master->wheel(0).target_mrad_s_sent, 123457);
  // The rim speeds these targets mean: 123.4567 rad/s / 20 · 0.05 m; reversed wheel 2.
  EXPECT_NEAR(b.master->wheel(0).reference_rim_speed_mps, 123.4567 / 20.0 * 0.05, 1e-12);
  EXPECT_NEAR(b.master->wheel(1).reference_rim_speed_mps, 50.0 / 20.0 * 0.05, 1e-12);
  EXPECT_EQ(b.master->wheel(2).reference_rim_speed_mps, 0.0);
  // The amplifiers follow (0.3 s; the reference motor's loop settles within 0.1 s), and
  // TPDO1's 0x2004 (0x606C in 0.1 rad/s) arrives unscaled in 0.1 rad/s steps.
  EXPECT_NEAR(b.master->wheel(0).motor_speed_rad_s, 123.4567, 1.0);
  EXPECT_NEAR(b.master->wheel(1).motor_speed_rad_s, -50.0, 1.0);
  EXPECT_NEAR(b.master->wheel(0).motor_speed_rad_s * 10.0, std::round(b.master->wheel(0).motor_speed_rad_s * 10.0), 1e-9);
  EXPECT_NEAR(b.master->wheel(1).rim_speed_mps, 50.0 / 20.0 * 0.05, 0.003);
  // One TPDO2 per SYNC (tpdo2_sync_divider 1) and per TPDO1.
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(b.master->wheel(i).tpdo2_count, 300u) << i;
    EXPECT_EQ(b.master->wheel(i).tpdo2_count, b.master->wheel(i).tpdo1_count) << i;
  }
}

// The frame that enables a drive (Switched on → Operation enabled) carries the plan's target
// and, after it, the budget: a drive recovering while its wheel still rolls follows the plan
// from its first tick in Operation enabled, clamped, instead of braking towards a target of 0
// at its full current limit until the next cycle.
TEST(CanMaster, TheFrameThatEnablesADriveCarriesItsTargetAndItsBudget) {
  MasterConfig config = kiwi_test::rigMasterConfig();
  for (auto& s : config.scaling) s.rated_torque_Nm = 0.15;
  Bench b(config);
  b.refs[0] = 0.2;
  b.refs[1] = -0.1;
  b.refs[2] = 0.05;
  const WheelForceCommand forces[3] = {{1.0, -2.0, 3.0}, {1.0, -2.0, 3.0}, {1.0, -2.0, 3.0}};
  b.forces = forces;
  bool enabled_seen[3] = {false, false, false};
  for (int k = 0; k < 200 && !b.master->allOperational(); ++k) {
    const std::size_t from = b.spied.size();
    b.cycle();
    for (std::size_t f = from; f < b.spied.size(); ++f) {
      for (std::uint8_t node = 1; node <= 3; ++node) {
        kiwi_co_rpdo1_t r;
        if (kiwi_co_rpdo1_decode(&b.spied[f].frame, node, &r) != KIWI_CO_OK) continue;
        const int i = node - 1;
        if (r.controlword != KIWI_CW_CMD_ENABLE_OPERATION || enabled_seen[i]) {
          if (!enabled_seen[i]) {
            EXPECT_EQ(r.target_velocity_mrad_s, 0) << "node " << int(node) << " before its enabling frame";
          }
          continue;
        }
        enabled_seen[i] = true;
        // 0.2 m/s at the rim → 0.2 / 0.05 · 20 = 80 rad/s at the motor (the rig's scaling).
        EXPECT_NEAR(r.target_velocity_mrad_s, config.scaling[i].rimSpeedToMotorMradPerS(b.refs[i]), 1.0) << "node " << int(node);
        EXPECT_NE(r.target_velocity_mrad_s, 0);
        kiwi_co_rpdo3_t p;
        ASSERT_LT(f + 1, b.spied.size());
        EXPECT_EQ(kiwi_co_rpdo3_decode(&b.spied[f + 1].frame, node, &p), KIWI_CO_OK) << "node " << int(node);
        // The amplifier enabled on the RPDO1 and kept the budget that followed it.
        EXPECT_EQ(b.rig->amplifier(i).drive_state, KIWI_CO402_OPERATION_ENABLED) << "node " << int(node);
        EXPECT_TRUE(b.rig->amplifier(i).torque_budget_held) << "node " << int(node);
      }
    }
  }
  ASSERT_TRUE(b.master->allOperational());
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(enabled_seen[i]) << "wheel " << i + 1;
}

TEST(CanMaster, SendsEachWheelsForceBudgetAsRpdo3AfterItsRpdo1) {
  MasterConfig config = kiwi_test::rigMasterConfig();
  for (auto& s : config.scaling) s.rated_torque_Nm = 0.15;  // the reference amplifier's 0x6076
  config.scaling[1].direction = -1.0;
  Bench b(config);
  const WheelForceCommand forces[3] = {{10.0, -5.0, 20.0}, {10.0, -5.0, 20.0}, {0.0, -1.0, 1.0}};
  b.forces = forces;
  // Nothing before the frame that enables a drive: an amplifier not Operation enabled would
  // not keep it. From that frame on (its RPDO1 enables the drive, the RPDO3 follows it).
  b.runUntil(0.1, [&] { return b.master->allOperational(); });
  ASSERT_TRUE(b.master->allOperational());
  const std::uint64_t before = b.master->txCounters().rpdo3;
  int early = 0, first_after_enabling_rpdo1 = 0;
  int per_node[4] = {0, 0, 0, 0};
  for (std::size_t k = 0; k < b.spied.size(); ++k) {
    kiwi_co_rpdo3_t p;
    kiwi_co_rpdo1_t r;
    for (std::uint8_t node = 1; node <= 3; ++node) {
      if (kiwi_co_rpdo3_decode(&b.spied[k].frame, node, &p) != KIWI_CO_OK) continue;
      if (per_node[node]++ == 0 && k > 0 && kiwi_co_rpdo1_decode(&b.spied[k - 1].frame, node, &r) == KIWI_CO_OK &&
          r.controlword == KIWI_CW_CMD_ENABLE_OPERATION)
        ++first_after_enabling_rpdo1;
      ++early;
    }
  }
  EXPECT_EQ(early, static_cast<int>(before));
  EXPECT_EQ(first_after_enabling_rpdo1, 3);  // each wheel's first one in its enabling cycle
  // The enabling cycle and the cycle after it (the statusword lags by one SYNC), per wheel.
  EXPECT_GE(before, 3u);
  EXPECT_LE(before, 6u);
  b.spied.clear();
  b.run(0.01);
  EXPECT_EQ(b.master->txCounters().rpdo3 - before, 30u);  // 3 wheels x 10 cycles
  // Rim force → motor torque: F · r / gear = F · 0.05 / 20; per mille of 0.15 N m.
  // 10 N → 166.7 ‰ (offset rounds), −5 N → 83.3 ‰ and 20 N → 333.3 ‰ (limits round down).
  kiwi_co_rpdo3_t w1{}, w2{}, w3{};
  int rpdo1_then_rpdo3 = 0;
  for (std::size_t k = 0; k < b.spied.size(); ++k) {
    kiwi_co_rpdo3_decode(&b.spied[k].frame, 1, &w1);
    kiwi_co_rpdo3_decode(&b.spied[k].frame, 2, &w2);
    kiwi_co_rpdo3_decode(&b.spied[k].frame, 3, &w3);
    kiwi_co_rpdo3_t p;
    kiwi_co_rpdo1_t r;
    if (kiwi_co_rpdo3_decode(&b.spied[k].frame, 1, &p) == KIWI_CO_OK && k > 0 &&
        kiwi_co_rpdo1_decode(&b.spied[k - 1].frame, 1, &r) == KIWI_CO_OK)
      ++rpdo1_then_rpdo3;
  }
  EXPECT_EQ(rpdo1_then_rpdo3, 10);
  EXPECT_EQ(w1.torque_offset_permille, 167);
  EXPECT_EQ(w1.positive_torque_limit_permille, 333);
  EXPECT_EQ(w1.negative_torque_limit_permille, 83);
  // A reversed motor: the offset changes sign and the limits swap.
  EXPECT_EQ(w2.torque_offset_permille, -167);
  EXPECT_EQ(w2.positive_torque_limit_permille, 83);
  EXPECT_EQ(w2.negative_torque_limit_permille, 333);
  EXPECT_EQ(w3.torque_offset_permille, 0);
  EXPECT_EQ(w3.positive_torque_limit_permille, 16);  // 1 N → 16.7 ‰
  EXPECT_EQ(w3.negative_torque_limit_permille, 16);
  EXPECT_EQ(b.master->wheel(1).torque_offset_permille_sent, -167);
  EXPECT_EQ(b.master->wheel(1).negative_torque_limit_permille_sent, 333);
  // The amplifier clamps its demand: wheel 3 holds 0 m/s within ±1 N (±0.025 A at kφ 0.03).
  EXPECT_LE(std::abs(b.master->wheel(2).current_A), 0.15 * 16.0 / 1000.0 / 0.03 + 0.02);
  // A non-finite budget is not sent (the amplifier holds the last one); huge ones saturate.
  const WheelForceCommand bad[3] = {{NAN, -1.0, 1.0}, {1.0, -INFINITY, 1.0}, {1e9, -1e9, 1e9}};
  b.forces = bad;
  const std::uint64_t good = b.master->txCounters().rpdo3;
  b.run(0.002);
  EXPECT_EQ(b.master->txCounters().rpdo3 - good, 2u);
  EXPECT_EQ(b.master->wheel(0).torque_offset_permille_sent, 167);
  EXPECT_EQ(b.master->wheel(1).torque_offset_permille_sent, -167);
  EXPECT_EQ(b.master->wheel(2).torque_offset_permille_sent, 32767);
  EXPECT_EQ(b.master->wheel(2).positive_torque_limit_permille_sent, 65535);
  EXPECT_EQ(b.master->wheel(2).negative_torque_limit_permille_sent, 65535);
  // Without forces (force_limits off) or without a rated torque: no RPDO3.
  b.forces = nullptr;
  const std::uint64_t sent = b.master->txCounters().rpdo3;
  b.run(0.01);
  EXPECT_EQ(b.master->txCounters().rpdo3, sent);
  MasterConfig no_rated = kiwi_test::rigMasterConfig();
  Bench c(no_rated);
  c.forces = forces;
  c.runUntil(0.1, [&] { return c.master->allOperational(); });
  c.run(0.01);
  EXPECT_EQ(c.master->txCounters().rpdo3, 0u);
}

TEST(MasterConfig, RejectsANegativeRatedTorque) {
  MasterConfig c = kiwi_test::rigMasterConfig();
  c.scaling[2].rated_torque_Nm = -1.0;
  EXPECT_EQ(validate(c), "scaling[2].rated_torque_Nm: must be >= 0 (0 = no force budget) (got -1)");
}

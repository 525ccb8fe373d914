// A drive that restarts while the master runs is commissioned again (CanMaster::
// enableRecommissioning, docs/can_protocol.md "Commissioning"): three firmware amplifiers on
// an InProcessBus, the start-up commissioning frame by frame, then the DriveController at
// 100 Hz with the amplifiers ticking at 1 kHz between its cycles; amplifier 2 power-cycles
// while the robot drives. Both drive profiles.
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/master/drive_controller.hpp"
#include "support/amplifier_rig.hpp"
#include "support/count_allocations.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace kiwi_controller;
using namespace kiwi_controller::master;

namespace {

constexpr double kPeriod_s = 0.01;  // 100 Hz control, as the node's default
constexpr int kAmplifierStepsPerCycle = 10;
constexpr std::uint16_t kCommissionedHeartbeat_ms = 50;  // not the firmware's power-on value
constexpr double kPowerOff_s = 0.05;

struct Spied {
  int cycle;
  kiwi_can_frame_t frame;
};

struct Rig {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> master_end = bus.connect();
  std::unique_ptr<can::Transport> spy_end = bus.connect();
  std::unique_ptr<can::Transport> amplifiers_end = bus.connect();
  std::unique_ptr<sim::AmplifierBank> amps = kiwi_test::rigAmplifiers(*amplifiers_end);
  MasterConfig config = kiwi_test::rigMasterConfig();
  CommissioningConfig commissioning;
  RobotModel model;
  std::vector<DriveIdentity> identities;
  std::unique_ptr<CanMaster> master;
  std::unique_ptr<DriveController> controller;
  CommandSlot slot;
  std::vector<Spied> spied;
  double now_s = 0.0;
  int cycles = 0;
  long cycle_allocations = 0;  ///< heap allocations inside the controller's (and master's) cycles

  explicit Rig(DriveProfile profile) {
    config.profile = profile;
    commissioning.heartbeat_period_ms = kCommissionedHeartbeat_ms;
    auto built = buildRobotModel(kiwi_test::rigRobotParams());
    EXPECT_TRUE(built.ok()) << built.error;
    model = built.model;
  }
  void spy() {
    kiwi_can_frame_t f;
    while (spy_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) spied.push_back({cycles, f});
  }
  // Start-up: commissioning before the loop (as the node), then the master and controller.
  void startUp() {
    DriveCommissioner c(config, commissioning);
    kiwi_can_frame_t f;
    for (int k = 0; k < 5000 && !c.finished(); ++k, now_s += 0.001) {
      c.step(now_s);
      while (c.nextFrame(f)) master_end->send(f);
      amps->step();
      while (master_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) c.onFrame(f, now_s);
    }
    while (c.nextFrame(f)) master_end->send(f);
    ASSERT_TRUE(c.ok()) << c.error();
    for (int i = 0; i < 3; ++i) identities.push_back(c.identity(i));
    spy();
    spied.clear();
    master = std::make_unique<CanMaster>(config, *master_end);
    DriveControllerConfig dc;
    dc.control_rate_hz = 1.0 / kPeriod_s;
    controller = std::make_unique<DriveController>(model, dc, *master);
  }
  void cycle() {
    const CommandSlot::Command command = slot.read();
    cycle_allocations += kiwi_test::allocationsDuring([&] { controller->cycle(now_s, command); });
    amps->step(kAmplifierStepsPerCycle);
    spy();
    now_s += kPeriod_s;
    ++cycles;
  }
  void drive(double vx, double vy, double wz, int n) {
    for (int k = 0; k < n; ++k) {
      slot.write(Twist(vx, vy, wz), now_s);
      cycle();
    }
  }
  void run(int n) {
    for (int k = 0; k < n; ++k) cycle();
  }
  void powerCycle(int wheel) {
    amps->powerOff(wheel, amps->timeNs() + static_cast<std::int64_t>(kPowerOff_s * 1e9));
  }
};

// An SDO request to `node` seen on the bus: client command specifier, index, subindex, data.
struct SdoRequest {
  std::uint8_t command;
  std::uint16_t index;
  std::uint8_t subindex;
  std::uint32_t value;
};

std::vector<SdoRequest> sdoRequests(const std::vector<Spied>& frames, std::uint8_t node) {
  std::vector<SdoRequest> out;
  for (const auto& s : frames) {
    if (s.frame.id != 0x600u + node || s.frame.dlc != 8) continue;
    const std::uint8_t cs = s.frame.data[0] >> 5;
    if (cs != 1 && cs != 2) continue;  // initiate download / upload only (not segments)
    out.push_back({cs, kiwi_co_get_u16(&s.frame.data[1]), s.frame.data[3], kiwi_co_get_u32(&s.frame.data[4])});
  }
  return out;
}

int countRequests(const std::vector<SdoRequest>& r, std::uint8_t command, std::uint16_t index, int subindex = -1) {
  int n = 0;
  for (const auto& q : r) n += q.command == command && q.index == index && (subindex < 0 || q.subindex == subindex);
  return n;
}

bool downloaded(const std::vector<SdoRequest>& r, std::uint16_t index, std::uint8_t subindex, std::uint32_t value) {
  for (const auto& q : r)
    if (q.command == 1 && q.index == index && q.subindex == subindex && q.value == value) return true;
  return false;
}

bool isNmtStart(const kiwi_can_frame_t& f, std::uint8_t node) {
  return f.id == 0x000 && f.dlc == 2 && f.data[0] == KIWI_CO_NMT_START && f.data[1] == node;
}

// Transfers of one commissioning of one node (drive_commissioning.cpp buildSteps): identity
// 0x1000, 0x1018:01..04, 0x1008, 0x1017, then kiwi: 3 + 4 + 5 mapping reads; cia402: 1 mode
// read, RPDO1 6, RPDO2..4 off 3, TPDO1 7, TPDO2 6, TPDO3..4 off 2, 0x6060 1.
constexpr int kIdentityTransfers = 7;
// kiwi: the identity, 0x1400:01/02, 0x1800:01/02, 0x1801:01, 0x1801:02 written (the TPDO2
// divider) and read back, then the mapping 0x1600, 0x1A00, 0x1A01
constexpr int kKiwiTransfers = kIdentityTransfers + 7 + 4 + 4 + 5;     // 27
constexpr int kCia402Transfers = kIdentityTransfers + 1 + 6 + 3 + 7 + 6 + 2 + 1;  // 33

class Recommissioning : public ::testing::TestWithParam<DriveProfile> {};

}  // namespace

TEST_P(Recommissioning, RestartedDriveIsCommissionedAgainAndTheRobotFollowsAFreshCommand) {
  const DriveProfile profile = GetParam();
  const bool cia402 = profile == DriveProfile::kCia402;
  Rig r(profile);
  r.startUp();
  ASSERT_TRUE(r.master);
  r.master->enableRecommissioning(r.commissioning, r.identities);
  r.drive(0.0, 0.4, 0.0, 150);
  ASSERT_EQ(r.controller->result().mode, DriveMode::kDriving);
  ASSERT_EQ(r.amps->amplifier(1).config.heartbeat_period_ms, kCommissionedHeartbeat_ms);

  r.spied.clear();
  r.cycle_allocations = 0;
  const int restart_cycle = r.cycles;
  r.powerCycle(1);
  bool fault_stopped = false, drove_after_stop = false, others_enabled = true;
  std::uint32_t heartbeat_after_boot = 0;
  int done_cycle = -1;
  // Bound: power off, then one transfer per control period (request in one cycle's
  // sendCycle, the answer in the next poll) plus the three segments of the 10-byte device
  // name 0x1008, NMT start, and the enable sequence (Operational, Shutdown → Ready, Switch
  // on → Switched on, Enable → Operation enabled: one SYNC each, and one more for the TPDO
  // that shows it) with one cycle to spare per step.
  const int transfers = (cia402 ? kCia402Transfers : kKiwiTransfers) + 3;
  const int bound = static_cast<int>(std::lround(kPowerOff_s / kPeriod_s)) + 1 + transfers + 1 + 2 * 5;
  for (int k = 0; k < bound + 50 && done_cycle < 0; ++k) {
    // Commands keep coming for 0.2 s (they must not drive), then stop, as in
    // DriveController.FaultStopsAllWheelsAndResumesOnlyOnAFreshCommand.
    if (k < 20) r.drive(0.0, 0.4, 0.0, 1);
    else r.run(1);
    if (fault_stopped && r.controller->result().mode != DriveMode::kFaultStop) drove_after_stop = true;
    fault_stopped |= r.controller->result().mode == DriveMode::kFaultStop;
    for (int i : {0, 2}) others_enabled &= r.master->wheel(i).drive_state == KIWI_CO402_OPERATION_ENABLED;
    if (r.master->wheel(1).recommissioning && heartbeat_after_boot == 0)
      heartbeat_after_boot = r.amps->amplifier(1).config.heartbeat_period_ms;
    if (r.master->wheel(1).recommissionings == 1 && r.master->allOperational()) done_cycle = r.cycles - restart_cycle;
  }
  EXPECT_TRUE(fault_stopped);
  EXPECT_FALSE(drove_after_stop);  // fault stop held throughout
  EXPECT_TRUE(others_enabled);
  ASSERT_GT(done_cycle, 0) << "not operational within " << bound + 50 << " cycles";
  EXPECT_LE(done_cycle, bound);
  std::printf("%s: drive 2 back in Operation enabled %d cycles after its power cut (bound %d)\n",
              cia402 ? "cia402" : "kiwi", done_cycle, bound);
  // The drive came back with its power-on heartbeat period; the master wrote the commissioned one.
  EXPECT_NE(heartbeat_after_boot, kCommissionedHeartbeat_ms);
  EXPECT_EQ(r.amps->amplifier(1).config.heartbeat_period_ms, kCommissionedHeartbeat_ms);
  EXPECT_EQ(r.amps->faultCounters().restarts, 1u);
  EXPECT_EQ(r.master->wheel(1).recommissionings, 1u);
  // What the re-commissioning read of 0x1018 (the firmware's "KIWI" vendor id and revision).
  EXPECT_EQ(r.master->wheel(1).recommissioned_vendor_id, 0x4B495749u);
  EXPECT_EQ(r.master->wheel(1).recommissioned_revision, 0x00010001u);
  EXPECT_EQ(r.master->wheel(0).recommissioned_revision, 0u);
  // and of 0x1008, the firmware's name (a wheel not re-commissioned has none)
  EXPECT_STREQ(r.master->wheel(1).recommissioned_device_name, "kiwi_servo");
  EXPECT_STREQ(r.master->wheel(0).recommissioned_device_name, "");
  EXPECT_EQ(r.master->wheel(0).recommissionings, 0u);
  EXPECT_EQ(r.master->wheel(2).recommissionings, 0u);
  EXPECT_EQ(r.master->wheel(1).recommission_failures, 0u);
  // the loop's cycles stayed allocation-free through the boot-up, the SDO and the enable
  EXPECT_EQ(r.cycle_allocations, 0);

  // SDO: node 2 only, the start-up's transfers.
  EXPECT_TRUE(sdoRequests(r.spied, 1).empty());
  EXPECT_TRUE(sdoRequests(r.spied, 3).empty());
  const std::vector<SdoRequest> q = sdoRequests(r.spied, 2);
  EXPECT_EQ(static_cast<int>(q.size()), cia402 ? kCia402Transfers : kKiwiTransfers);
  EXPECT_EQ(countRequests(q, 2, 0x1000, 0), 1);
  EXPECT_EQ(countRequests(q, 2, 0x1018), 4);
  EXPECT_EQ(countRequests(q, 2, 0x1008, 0), 1);
  EXPECT_TRUE(downloaded(q, 0x1017, 0, kCommissionedHeartbeat_ms));
  if (cia402) {
    EXPECT_TRUE(downloaded(q, 0x1400, 1, 0x80000202u));
    EXPECT_TRUE(downloaded(q, 0x1600, 0, 0));
    EXPECT_TRUE(downloaded(q, 0x1600, 1, 0x60400010u));
    EXPECT_TRUE(downloaded(q, 0x1600, 2, 0x60FF0020u));
    EXPECT_TRUE(downloaded(q, 0x1600, 0, 2));
    EXPECT_TRUE(downloaded(q, 0x1400, 1, 0x202u));
    EXPECT_TRUE(downloaded(q, 0x1A00, 1, 0x60410010u));
    EXPECT_TRUE(downloaded(q, 0x1A00, 2, 0x606C0020u));
    EXPECT_TRUE(downloaded(q, 0x1A01, 1, 0x60640020u));
    EXPECT_TRUE(downloaded(q, 0x6060, 0, KIWI_CO_MODE_CSV));
    EXPECT_EQ(countRequests(q, 1, 0x1600), 4);
  } else {
    EXPECT_EQ(countRequests(q, 1, 0x1017), 1);  // the downloads: heartbeat and TPDO2's type
    EXPECT_TRUE(downloaded(q, 0x1801, 2, 10));
    int downloads = 0;
    for (const auto& s : q) downloads += s.command == 1;
    EXPECT_EQ(downloads, 2);
    EXPECT_EQ(countRequests(q, 2, 0x1400), 2);
    EXPECT_EQ(countRequests(q, 2, 0x1800), 2);
    EXPECT_EQ(countRequests(q, 2, 0x1801), 2);
    EXPECT_EQ(countRequests(q, 2, 0x1600), 4);
    EXPECT_EQ(countRequests(q, 2, 0x1A00), 4);
    EXPECT_EQ(countRequests(q, 2, 0x1A01), 5);
  }
  // CiA 301: between its boot-up and its NMT start node 2 gets SDO only (no RPDO), the NMT
  // start follows the last transfer; nodes 1 and 3 get no NMT at all.
  int boot = -1, start = -1, last_request = -1, pdo_to_2_before_start = 0, nmt_to_others = 0, starts_of_2 = 0;
  for (int k = 0; k < static_cast<int>(r.spied.size()); ++k) {
    const kiwi_can_frame_t& f = r.spied[k].frame;
    if (boot < 0 && f.id == 0x702 && f.dlc == 1 && f.data[0] == KIWI_CO_NMT_STATE_BOOTUP) boot = k;
    if (f.id == 0x602) last_request = k;
    if (isNmtStart(f, 2)) {
      ++starts_of_2;
      if (start < 0) start = k;
    }
    if (isNmtStart(f, 1) || isNmtStart(f, 3) || (f.id == 0x000 && f.dlc == 2 && f.data[1] != 2)) ++nmt_to_others;
    if (boot >= 0 && start < 0 && (f.id == 0x202 || f.id == 0x302 || f.id == 0x402 || f.id == 0x502))
      ++pdo_to_2_before_start;
  }
  ASSERT_GE(boot, 0);
  ASSERT_GT(start, boot);
  EXPECT_GT(start, last_request);
  EXPECT_EQ(starts_of_2, 1);
  EXPECT_EQ(pdo_to_2_before_start, 0);
  EXPECT_EQ(nmt_to_others, 0);

  // The resumption rule is unchanged: operational again, still stopped until a fresh command.
  // (1.5 s: the braking from 0.4 m/s at the limiter's deceleration has ended by then)
  r.run(150);
  EXPECT_EQ(r.controller->result().mode, DriveMode::kFaultStop);
  EXPECT_EQ(r.controller->result().limiter.wheel_speeds_mps.cwiseAbs().maxCoeff(), 0.0);
  r.drive(0.4, 0.0, 0.0, 200);
  const CycleResult& res = r.controller->result();
  ASSERT_EQ(res.mode, DriveMode::kDriving);
  EXPECT_NEAR(res.limiter.limited_twist.x(), 0.4, 1e-9);
  WheelVector expected(3);
  inverseKinematics(r.model, res.limiter.limited_twist, expected);
  EXPECT_NEAR(expected[0], 0.4, 1e-12);
  EXPECT_NEAR(expected[1], -0.2, 1e-12);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.master->wheel(i).reference_rim_speed_mps, expected[i], 1e-12) << i;
    // 0x60FF in mrad/s at the motor in both profiles (the rig's unit is the firmware's)
    EXPECT_EQ(r.master->wheel(i).target_velocity_sent,
              std::lround(expected[i] / kiwi_test::kRigWheelRadius_m * kiwi_test::kRigGearRatio * 1000.0))
        << i;
    // and the drive follows it: the restarted one too (in cia402 only with the mapping rewritten)
    EXPECT_NEAR(r.master->wheel(i).rim_speed_mps, expected[i], 0.01) << i;
  }
  EXPECT_EQ(r.master->wheel(1).drive_state, KIWI_CO402_OPERATION_ENABLED);
  EXPECT_EQ(r.master->rxCounters().bad_dlc, 0u);
}

TEST_P(Recommissioning, ReplacedDriveWithAnotherIdentityStaysInFault) {
  const DriveProfile profile = GetParam();
  Rig r(profile);
  r.startUp();
  ASSERT_TRUE(r.master);
  // Start-up found another vendor at node 2 than the drive that answers after the restart
  // (the firmware's vendor id is a constant: the replacement is on the start-up side).
  std::vector<DriveIdentity> found = r.identities;
  ASSERT_EQ(found[1].vendor_id, 0x4B495749u);
  found[1].vendor_id = 0x12345678u;
  r.master->enableRecommissioning(r.commissioning, found);
  r.drive(0.0, 0.4, 0.0, 150);
  ASSERT_EQ(r.controller->result().mode, DriveMode::kDriving);
  r.spied.clear();
  r.powerCycle(1);
  r.drive(0.0, 0.4, 0.0, 100);  // 1 s: far more than the 0x1018 read needs
  const WheelFeedback& w = r.master->wheel(1);
  EXPECT_EQ(w.recommission_failures, 1u);
  EXPECT_EQ(w.recommissionings, 0u);
  EXPECT_FALSE(w.recommissioning);
  EXPECT_TRUE(w.faults & kFaultRecommissioning);
  EXPECT_STREQ(w.recommission_error, "node 2: identity 0x1018:01 (vendor id) = 0x4B495749, at start-up 0x12345678");
  std::string why;
  r.master->describeFault(why);
  EXPECT_EQ(why,
            "wheel 2 (node 2): restarted, re-commissioning failed: node 2: identity 0x1018:01 (vendor id) = "
            "0x4B495749, at start-up 0x12345678");
  EXPECT_EQ(r.master->busState(), BusState::kFault);
  EXPECT_EQ(r.controller->result().mode, DriveMode::kFaultStop);
  EXPECT_EQ(r.controller->result().limiter.wheel_speeds_mps.cwiseAbs().maxCoeff(), 0.0);
  // Refused after the vendor id: 0x1000 and 0x1018:01 only; after its boot-up no NMT start
  // and no PDO for node 2 (before it, the master did not know the drive was off).
  EXPECT_EQ(sdoRequests(r.spied, 2).size(), 2u);
  int to_node_2 = 0;
  bool booted = false;
  for (const auto& s : r.spied) {
    booted |= s.frame.id == 0x702 && s.frame.dlc == 1 && s.frame.data[0] == KIWI_CO_NMT_STATE_BOOTUP;
    if (booted)
      to_node_2 += isNmtStart(s.frame, 2) || s.frame.id == 0x202 || s.frame.id == 0x302 || s.frame.id == 0x402;
  }
  EXPECT_TRUE(booted);
  EXPECT_EQ(to_node_2, 0);
  EXPECT_EQ(w.nmt_state, KIWI_CO_NMT_STATE_PRE_OPERATIONAL);
  EXPECT_EQ(r.master->wheel(0).drive_state, KIWI_CO402_OPERATION_ENABLED);
  EXPECT_EQ(r.master->wheel(2).drive_state, KIWI_CO402_OPERATION_ENABLED);
}

TEST_P(Recommissioning, ASecondRestartDuringReCommissioningStartsItOver) {
  const bool cia402 = GetParam() == DriveProfile::kCia402;
  Rig r(GetParam());
  r.startUp();
  ASSERT_TRUE(r.master);
  r.master->enableRecommissioning(r.commissioning, r.identities);
  r.drive(0.0, 0.4, 0.0, 150);
  ASSERT_EQ(r.controller->result().mode, DriveMode::kDriving);
  r.spied.clear();
  r.powerCycle(1);
  int k = 0;
  for (; k < 100 && !r.master->wheel(1).recommissioning; ++k) r.run(1);
  ASSERT_TRUE(r.master->wheel(1).recommissioning);
  r.run(10);  // ten transfers in: the drive loses power again, one answer outstanding
  ASSERT_TRUE(r.master->wheel(1).recommissioning);
  const int second_cut = r.cycles;
  r.powerCycle(1);
  // the same bound as one restart, from the second power cut
  const int transfers = (cia402 ? kCia402Transfers : kKiwiTransfers) + 3;
  const int bound = static_cast<int>(std::lround(kPowerOff_s / kPeriod_s)) + 1 + transfers + 1 + 2 * 5;
  int done = -1;
  for (int n = 0; n < bound + 50 && done < 0; ++n) {
    r.run(1);
    if (r.master->wheel(1).recommissionings == 1 && r.master->allOperational()) done = r.cycles - second_cut;
  }
  ASSERT_GT(done, 0);
  EXPECT_LE(done, bound);
  EXPECT_EQ(r.amps->faultCounters().restarts, 2u);
  EXPECT_EQ(r.master->wheel(1).recommissionings, 1u);
  EXPECT_EQ(r.master->wheel(1).recommission_failures, 0u);
  EXPECT_EQ(countRequests(sdoRequests(r.spied, 2), 2, 0x1000, 0), 2);  // started twice
  // after the second boot-up: every transfer from the first again, none left over from before
  std::vector<Spied> after_second_boot;
  int boots = 0;
  for (const auto& f : r.spied) {
    boots += f.frame.id == 0x702 && f.frame.dlc == 1 && f.frame.data[0] == KIWI_CO_NMT_STATE_BOOTUP;
    if (boots == 2) after_second_boot.push_back(f);
  }
  EXPECT_EQ(boots, 2);
  const std::vector<SdoRequest> q = sdoRequests(after_second_boot, 2);
  ASSERT_FALSE(q.empty());
  EXPECT_EQ(q.front().index, 0x1000);
  EXPECT_EQ(static_cast<int>(q.size()), cia402 ? kCia402Transfers : kKiwiTransfers);
  EXPECT_EQ(r.amps->amplifier(1).config.heartbeat_period_ms, kCommissionedHeartbeat_ms);
  r.drive(0.4, 0.0, 0.0, 200);
  ASSERT_EQ(r.controller->result().mode, DriveMode::kDriving);
  EXPECT_NEAR(r.master->wheel(1).rim_speed_mps, -0.2, 0.01);
}

INSTANTIATE_TEST_SUITE_P(Profiles, Recommissioning, ::testing::Values(DriveProfile::kKiwi, DriveProfile::kCia402),
                         [](const ::testing::TestParamInfo<DriveProfile>& info) {
                           return info.param == DriveProfile::kCia402 ? "cia402" : "kiwi";
                         });

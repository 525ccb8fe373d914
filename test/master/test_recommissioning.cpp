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

#include <Eigen/Geometry>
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
  DriveControllerConfig drive_config;  ///< control_rate_hz is the rig's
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
    DriveControllerConfig dc = drive_config;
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

// The kinetic energy ½ νᵀ M ν of a body twist (v_x, v_y, ω) at base_link, the CoG at c.
double kineticEnergy_J(const RobotParams& p, const Twist& nu) {
  const double vx = nu.x() - nu.z() * p.cog_m.y(), vy = nu.y() + nu.z() * p.cog_m.x();
  return 0.5 * p.mass_kg * (vx * vx + vy * vy) + 0.5 * p.inertia_z_kgm2 * nu.z() * nu.z();
}

// The twist of least kinetic energy that wheels `a` and `b` can reach from ν0, the third making
// no force: the M-orthogonal projection of ν0 onto the twists that leave their rims at rest,
// n = J_a × J_b (derived here independently of DriveController::leastEnergyTwist).
Twist coastingTwist(const RobotModel& model, const Twist& nu0, int a, int b) {
  const Eigen::Vector3d ja = model.inverse_jacobian.row(a).transpose(), jb = model.inverse_jacobian.row(b).transpose();
  const Eigen::Vector3d n = ja.cross(jb);
  const RobotParams& p = model.params;
  Eigen::Matrix3d mass;
  mass << p.mass_kg, 0.0, -p.mass_kg * p.cog_m.y(), 0.0, p.mass_kg, p.mass_kg * p.cog_m.x(), -p.mass_kg * p.cog_m.y(),
      p.mass_kg * p.cog_m.x(), p.inertia_z_kgm2 + p.mass_kg * p.cog_m.head<2>().squaredNorm();
  return n * (n.dot(mass * nu0) / n.dot(mass * n));
}

// A drive that stays off during a stop (restarted, its identity refused: no feedback, the plan
// runs open loop): the two powered wheels can change the twist only within ν0 + span(M⁻¹ J_pᵀ),
// so the plan brakes towards that set's least-energy twist ν* (their rims at rest) instead of
// zero. Its energy never grows, |ω| stays within the start's and ν*'s, the powered references
// reach rest within the braking time of their rims, and the plan ends at zero.
TEST_P(Recommissioning, ADriveThatStaysOffStopsThePoweredRimsWithoutSpinningUp) {
  for (const Twist& command : {Twist(0.0, 0.4, 0.0), Twist(-0.6, 0.3, -1.8)}) {
    Rig r(GetParam());
    r.drive_config.fault_aware_braking = true;  // (the default)
    r.startUp();
    ASSERT_TRUE(r.master);
    std::vector<DriveIdentity> found = r.identities;
    found[1].vendor_id = 0x12345678u;
    r.master->enableRecommissioning(r.commissioning, found);
    r.drive(command.x(), command.y(), command.z(), 150);
    ASSERT_EQ(r.controller->result().mode, DriveMode::kDriving);
    r.powerCycle(1);
    int stop_cycle = -1, powered_rest_cycle = -1, zero_cycle = -1;
    Twist nu0 = Twist::Zero(), target = Twist::Zero();
    double energy0_J = 0.0, last_energy_J = 0.0, max_energy_rise_J = 0.0, max_wz = 0.0, energy_at_rest_J = -1.0;
    double last_powered_mps = 1e9, max_powered_rise_mps = 0.0;
    for (int k = 0; k < 300; ++k) {
      const Twist before = r.controller->result().limiter.limited_twist;
      r.drive(command.x(), command.y(), command.z(), 1);  // the teleop keeps publishing
      const CycleResult& res = r.controller->result();
      if (res.mode != DriveMode::kFaultStop) {
        ASSERT_LT(stop_cycle, 0) << "drove again after the fault stop";
        continue;
      }
      const Twist& nu = res.limiter.limited_twist;
      if (stop_cycle < 0) {
        stop_cycle = k;
        nu0 = before;  // the twist the stop started from
        target = coastingTwist(r.model, nu0, 0, 2);
        energy0_J = last_energy_J = kineticEnergy_J(r.model.params, nu0);
      }
      const double energy_J = kineticEnergy_J(r.model.params, nu);
      max_energy_rise_J = std::max(max_energy_rise_J, energy_J - last_energy_J);
      last_energy_J = energy_J;
      max_wz = std::max(max_wz, std::abs(nu.z()));
      const double powered = std::max(std::abs(res.limiter.wheel_speeds_mps[0]), std::abs(res.limiter.wheel_speeds_mps[2]));
      max_powered_rise_mps = std::max(max_powered_rise_mps, powered - last_powered_mps);
      last_powered_mps = powered;
      if (powered_rest_cycle < 0 && powered <= 1e-3) {
        powered_rest_cycle = k;
        energy_at_rest_J = energy_J;
      }
      if (zero_cycle < 0 && res.limiter.wheel_speeds_mps.cwiseAbs().maxCoeff() == 0.0) zero_cycle = k;
    }
    ASSERT_GE(stop_cycle, 0);
    ASSERT_GT(powered_rest_cycle, 0);
    ASSERT_GT(zero_cycle, 0);
    // The powered rims' braking time: they slow together (J_p ν shrinks along one ray) with
    // rim rates (J_p M⁻¹ J_pᵀ) f_p, so the wheel forces f_p = −ṡ (J_p M⁻¹ J_pᵀ)⁻¹ J_p ν0; each
    // brakes with at most μ·safety of its static load less the force that holds the start
    // twist's turn: T = max_i |f_i(ṡ = 1)| / (μ·safety·load_i − |F_turn,i|).
    const RobotParams& p = r.model.params;
    Eigen::Matrix3d mass;
    mass << p.mass_kg, 0.0, -p.mass_kg * p.cog_m.y(), 0.0, p.mass_kg, p.mass_kg * p.cog_m.x(), -p.mass_kg * p.cog_m.y(),
        p.mass_kg * p.cog_m.x(), p.inertia_z_kgm2 + p.mass_kg * p.cog_m.head<2>().squaredNorm();
    Eigen::Matrix<double, 2, 3> jp;
    jp.row(0) = r.model.inverse_jacobian.row(0);
    jp.row(1) = r.model.inverse_jacobian.row(2);
    const Eigen::Vector2d force_N = (jp * mass.inverse() * jp.transpose()).inverse() * (jp * nu0);
    Eigen::Vector3d turn_N, load_N;
    wheelForces(r.model, cogAcceleration(r.model, nu0, Twist::Zero()), turn_N, load_N);
    double braking_s = 0.0;
    for (int j = 0; j < 2; ++j) {
      const int i = j == 0 ? 0 : 2;
      const double available_N = p.usableFriction() * r.model.static_load_N(i) - std::abs(turn_N(i));
      ASSERT_GT(available_N, 0.0);
      braking_s = std::max(braking_s, std::abs(force_N(j)) / available_N);
    }
    const double rest_s = (powered_rest_cycle - stop_cycle) * kPeriod_s;
    std::printf("%s from (%.3f, %.3f, %.3f): nu* (%.3f, %.3f, %.3f); energy %.3f J, at the powered rims' rest %.3f J "
                "(nu*: %.3f J), largest rise %.2e J; max |w| %.3f; fault stop %d cycles after the power cut, powered "
                "rims at rest %.2f s later (braking time %.2f s), plan zero %d cycles after the stop\n",
                GetParam() == DriveProfile::kCia402 ? "cia402" : "kiwi", nu0.x(), nu0.y(), nu0.z(), target.x(),
                target.y(), target.z(), energy0_J, energy_at_rest_J, kineticEnergy_J(p, target), max_energy_rise_J,
                max_wz, stop_cycle, rest_s, braking_s, zero_cycle - stop_cycle);
    EXPECT_LE(max_energy_rise_J, 1e-6 * energy0_J);        // braking only, never a spin-up
    EXPECT_LE(energy_at_rest_J, kineticEnergy_J(p, target) + 0.01 * energy0_J);  // no more than ν*'s left
    EXPECT_LE(max_wz, std::max(std::abs(nu0.z()), std::abs(target.z())) + 0.01);
    EXPECT_LE(max_powered_rise_mps, 1e-6);  // the largest powered rim only slows
    EXPECT_LE(rest_s, 1.1 * braking_s + 2 * kPeriod_s);  // 10 % for the load transfer T leaves out
    EXPECT_EQ(zero_cycle, powered_rest_cycle + 1);  // open loop the plan then drops the coast
  }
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

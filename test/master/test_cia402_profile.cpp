// The master in the cia402 drive profile (MasterConfig::profile, docs/can_protocol.md
// "Drive profiles"): commissioning maps the standard objects into the firmware amplifiers by
// SDO (lockstep, 1 kHz), the cyclic frames carry them, the drives follow; and the units of a
// drive that is not ours (rpm) on the wire.
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/master/sdo_client.hpp"
#include "support/amplifier_rig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace kiwi_controller;
using namespace kiwi_controller::master;

namespace {

MasterConfig cia402Config() {
  MasterConfig c = kiwi_test::rigMasterConfig();
  c.profile = DriveProfile::kCia402;
  return c;
}

struct Bench {
  explicit Bench(const std::function<void(sim::AmplifierBankConfig&)>& edit = nullptr)
      : rig(kiwi_test::rigAmplifiers(*amplifiers_end, edit)) {}
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> master_end = bus.connect();
  std::unique_ptr<can::Transport> spy_end = bus.connect();
  std::unique_ptr<can::Transport> amplifiers_end = bus.connect();
  std::unique_ptr<sim::AmplifierBank> rig;
  std::vector<kiwi_can_frame_t> spied;
  double now_s = 0.0;

  void spy() {
    kiwi_can_frame_t f;
    while (spy_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) spied.push_back(f);
  }
  // Commissioning frame by frame, the amplifiers ticking at 1 kHz.
  void commission(DriveCommissioner& c, double max_s) {
    kiwi_can_frame_t f;
    for (double end = now_s + max_s; !c.finished() && now_s < end; now_s += 0.001) {
      c.step(now_s);
      while (c.nextFrame(f)) master_end->send(f);
      rig->step();
      while (master_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) c.onFrame(f, now_s);
      spy();
    }
    while (c.nextFrame(f)) master_end->send(f);
  }
  std::uint32_t upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
    SdoClient client(0.5);
    client.startUpload(node, index, sub, now_s);
    kiwi_can_frame_t f;
    for (int k = 0; k < 1000 && client.busy(); ++k, now_s += 0.001) {
      while (client.nextFrame(f)) master_end->send(f);
      rig->step();
      while (master_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) client.onFrame(f, now_s);
      client.onTime(now_s);
    }
    EXPECT_EQ(client.state(), SdoState::kDone) << client.describe();
    return client.valueU32();
  }
};

}  // namespace

TEST(Cia402Profile, CommissioningMapsTheStandardObjectsAndTheDrivesFollow) {
  Bench b;
  const MasterConfig config = cia402Config();
  ASSERT_EQ(validate(config), "");
  DriveCommissioner commissioner(config, CommissioningConfig{});
  b.commission(commissioner, 5.0);
  ASSERT_TRUE(commissioner.ok()) << commissioner.error();
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(commissioner.identity(i).supported_modes, 0x180u) << i;  // csp + csv
    EXPECT_TRUE(commissioner.identity(i).pdos_configured) << i;
  }
  // one NMT "enter Pre-operational" per node, before its mapping
  int preop = 0;
  for (const auto& f : b.spied) preop += f.id == 0x000 && f.dlc == 2 && f.data[0] == 0x80;
  EXPECT_EQ(preop, 3);
  // the mapping as the drives now hold it (node 2)
  EXPECT_EQ(b.upload(2, 0x1600, 0), 2u);
  EXPECT_EQ(b.upload(2, 0x1600, 1), 0x60400010u);
  EXPECT_EQ(b.upload(2, 0x1600, 2), 0x60FF0020u);
  EXPECT_EQ(b.upload(2, 0x1400, 1), 0x202u);
  EXPECT_EQ(b.upload(2, 0x1401, 1), 0x80000302u);  // no force budget: RPDO2 off
  EXPECT_EQ(b.upload(2, 0x1402, 1), 0x80000402u);  // RPDO3 off
  EXPECT_EQ(b.upload(2, 0x1A00, 0), 2u);
  EXPECT_EQ(b.upload(2, 0x1A00, 1), 0x60410010u);
  EXPECT_EQ(b.upload(2, 0x1A00, 2), 0x606C0020u);
  EXPECT_EQ(b.upload(2, 0x1800, 2), 1u);  // every SYNC
  EXPECT_EQ(b.upload(2, 0x1801, 2), 10u);  // every 10th SYNC (tpdo2_sync_divider)
  EXPECT_EQ(b.upload(2, 0x1A01, 0), 1u);
  EXPECT_EQ(b.upload(2, 0x1A01, 1), 0x60640020u);
  EXPECT_EQ(b.upload(2, 0x6060, 0), 9u);

  // The cyclic master with the standard layout: 0.25 m/s at the rims = 100 rad/s at the motors.
  CanMaster m(config, *b.master_end);
  const double refs[3] = {0.25, -0.25, 0.0};
  b.spied.clear();
  for (int k = 0; k < 600; ++k, b.now_s += 0.001) {
    m.poll(b.now_s);
    m.sendCycle(b.now_s, refs);
    b.rig->step();
    b.spy();
  }
  m.poll(b.now_s);
  ASSERT_TRUE(m.allOperational()) << toString(m.busState());
  // RPDO1 = controlword + 0x60FF (mrad/s), 6 bytes: Enable operation, 100000 = 0x000186A0
  const kiwi_can_frame_t* last_rpdo1 = nullptr;
  int rpdo2 = 0, rpdo3 = 0;
  for (const auto& f : b.spied) {
    if (f.id == 0x201) last_rpdo1 = &f;
    rpdo2 += f.id >= 0x301 && f.id <= 0x303;
    rpdo3 += f.id >= 0x401 && f.id <= 0x403;
  }
  ASSERT_NE(last_rpdo1, nullptr);
  ASSERT_EQ(last_rpdo1->dlc, 6u);
  const std::vector<std::uint8_t> expected = {0x0F, 0x00, 0xA0, 0x86, 0x01, 0x00};
  EXPECT_EQ(std::vector<std::uint8_t>(last_rpdo1->data, last_rpdo1->data + 6), expected);
  EXPECT_EQ(rpdo2, 0);
  EXPECT_EQ(rpdo3, 0);
  EXPECT_EQ(m.wheel(1).target_velocity_sent, -100000);
  // feedback from TPDO1 (0x606C in mrad/s: no 0.1 rad/s steps) and TPDO2 (0x6064)
  EXPECT_NEAR(m.wheel(0).motor_speed_rad_s, 100.0, 1.0);
  EXPECT_NEAR(m.wheel(1).motor_speed_rad_s, -100.0, 1.0);
  EXPECT_NEAR(m.wheel(0).rim_speed_mps, 0.25, 0.003);
  EXPECT_NEAR(m.wheel(2).motor_speed_rad_s, 0.0, 0.5);
  // TPDO2 (the position) on every 10th of the 600 SYNCs, counted from the first after NMT start
  EXPECT_GE(m.wheel(0).tpdo2_count, 55u);
  EXPECT_LE(m.wheel(0).tpdo2_count, 60u);
  EXPECT_EQ(m.wheel(0).position_count, m.wheel(0).tpdo2_count);
  EXPECT_FALSE(m.wheel(0).has_tpdo2);  // no currents, bus voltage or fault bits in this layout
  EXPECT_EQ(m.wheel(0).drive_state, KIWI_CO402_OPERATION_ENABLED);
  // ~0.5 s at up to 100 rad/s: the wheel turned forward, wheel 2 backward
  EXPECT_GT(m.wheel(0).position_rad, 1.0);
  EXPECT_LT(m.wheel(1).position_rad, -1.0);
  EXPECT_EQ(m.rxCounters().bad_dlc, 0u);
}

TEST(Cia402Profile, KiwiProfileRefusesTheRemappedAmplifiers) {
  Bench b;
  DriveCommissioner kiwi_first(kiwi_test::rigMasterConfig(), CommissioningConfig{});
  b.commission(kiwi_first, 5.0);
  ASSERT_TRUE(kiwi_first.ok()) << kiwi_first.error();  // the firmware's default mapping
  DriveCommissioner remap(cia402Config(), CommissioningConfig{});
  b.commission(remap, 5.0);
  ASSERT_TRUE(remap.ok()) << remap.error();
  DriveCommissioner kiwi(kiwi_test::rigMasterConfig(), CommissioningConfig{});
  b.commission(kiwi, 5.0);
  EXPECT_EQ(kiwi.error(),
            "node 1: PDO mapping 0x1600:00 = 0x00000002, the kiwi default is 0x00000003 (drive_profile kiwi needs the "
            "default mapping; drive_profile cia402 maps the standard objects)");
}

TEST(Cia402Profile, ForceBudgetGoesToRpdo2) {
  Bench b;
  MasterConfig config = cia402Config();
  for (auto& s : config.scaling) s.rated_torque_Nm = 0.15;
  CommissioningConfig cc;
  cc.force_budget = true;
  DriveCommissioner commissioner(config, cc);
  b.commission(commissioner, 5.0);
  ASSERT_TRUE(commissioner.ok()) << commissioner.error();
  EXPECT_EQ(b.upload(1, 0x1401, 1), 0x301u);
  EXPECT_EQ(b.upload(1, 0x1601, 0), 3u);
  EXPECT_EQ(b.upload(1, 0x1601, 3), 0x60E10010u);
  CanMaster m(config, *b.master_end);
  const double refs[3] = {0.1, 0.1, 0.1};
  const WheelForceCommand forces[3] = {{1.0, -20.0, 20.0}, {1.0, -20.0, 20.0}, {1.0, -20.0, 20.0}};
  b.spied.clear();
  for (int k = 0; k < 100; ++k, b.now_s += 0.001) {
    m.poll(b.now_s);
    m.sendCycle(b.now_s, refs, true, forces);
    b.rig->step();
    b.spy();
  }
  ASSERT_TRUE(m.allOperational());
  const kiwi_can_frame_t* budget = nullptr;
  for (const auto& f : b.spied)
    if (f.id == 0x301) budget = &f;
  ASSERT_NE(budget, nullptr);
  ASSERT_EQ(budget->dlc, 6u);
  // 20 N · 0.05 m / 20 = 0.05 N m = 333.3 ‰ of 0.15 N m → 333; offset 1 N → 16.7 → 17
  EXPECT_EQ(kiwi_co_get_u16(&budget->data[0]), 17u);
  EXPECT_EQ(kiwi_co_get_u16(&budget->data[2]), 333u);
  EXPECT_EQ(kiwi_co_get_u16(&budget->data[4]), 333u);
}

// The torques are per mille of each drive's own 0x6076: commissioning reads it (force budget
// on), the master scales with it, a drive reporting 0 is refused, and a restarted drive whose
// rated torque changed is refused against the start-up value.
TEST(Cia402Profile, RatedTorqueIsReadFromTheDriveAndScalesTheBudget) {
  for (DriveProfile profile : {DriveProfile::kKiwi, DriveProfile::kCia402}) {
    Bench b([](sim::AmplifierBankConfig& c) { c.amplifiers[1].rated_torque_mNm = 300u; });
    MasterConfig config = cia402Config();
    config.profile = profile;
    for (auto& s : config.scaling) s.rated_torque_Nm = 0.15;
    CommissioningConfig cc;
    cc.force_budget = true;
    DriveCommissioner commissioner(config, cc);
    b.commission(commissioner, 5.0);
    ASSERT_TRUE(commissioner.ok()) << commissioner.error();
    std::vector<DriveIdentity> ids;
    for (int i = 0; i < 3; ++i) ids.push_back(commissioner.identity(i));
    EXPECT_EQ(ids[0].rated_torque_mNm, 150u);
    EXPECT_EQ(ids[1].rated_torque_mNm, 300u);
    EXPECT_EQ(ids[2].rated_torque_mNm, 150u);
    const std::vector<std::string> lines = adoptRatedTorques(ids, config);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0], "wheel 2 (node 2): rated torque 0x6076 = 0.3 N m, the robot's motor gives 0.15 N m: "
                        "the force budget is scaled with the drive's");
    EXPECT_DOUBLE_EQ(config.scaling[0].rated_torque_Nm, 0.15);
    EXPECT_DOUBLE_EQ(config.scaling[1].rated_torque_Nm, 0.3);
    // 20 N · 0.05 m / 20 = 0.05 N m: 333 ‰ of 0.15 N m, 167 ‰ of the second drive's 0.3 N m.
    EXPECT_NEAR(config.scaling[0].rimForceToPermille(20.0), 333.3, 0.1);
    EXPECT_NEAR(config.scaling[1].rimForceToPermille(20.0), 166.7, 0.1);

    // Re-commissioning expects the start-up value.
    CommissioningConfig again = cc;
    ExpectedIdentity e;
    e.rated_torque_mNm = 150;
    e.from_start_up = true;
    again.expected = {ExpectedIdentity{}, e, ExpectedIdentity{}};
    Bench b2([](sim::AmplifierBankConfig& c) { c.amplifiers[1].rated_torque_mNm = 300u; });
    DriveCommissioner recommissioner(cia402Config(), again);
    b2.commission(recommissioner, 5.0);
    ASSERT_TRUE(recommissioner.finished());
    EXPECT_EQ(recommissioner.error(),
              "node 2: rated torque 0x6076 = 300 mN m, at start-up 150 mN m (the master's torque scaling was made with it)");
  }
  Bench zero([](sim::AmplifierBankConfig& c) { c.amplifiers[2].rated_torque_mNm = 0u; });
  CommissioningConfig cc;
  cc.force_budget = true;
  DriveCommissioner commissioner(cia402Config(), cc);
  zero.commission(commissioner, 5.0);
  ASSERT_TRUE(commissioner.finished());
  EXPECT_EQ(commissioner.error(), "node 3: rated torque 0x6076 = 0: the force budget's torques are per mille of it "
                                  "(set the drive's rated torque, or force_limits false)");
  // Without the force budget 0x6076 is not read.
  Bench off;
  DriveCommissioner plain(cia402Config(), CommissioningConfig{});
  off.commission(plain, 5.0);
  ASSERT_TRUE(plain.ok()) << plain.error();
  EXPECT_EQ(plain.identity(0).rated_torque_mNm, 0u);
}

TEST(Cia402Profile, VelocityUnitOfAForeignDriveOnTheWire) {
  // One drive in rpm (a maxon EPOS4's 0x60FF/0x606C): frames injected, no amplifier.
  can::InProcessBus bus;
  auto master_end = bus.connect(), drive_end = bus.connect();
  MasterConfig config = cia402Config();
  config.node_ids = {5};
  config.scaling.resize(1);
  config.scaling[0].velocity_unit_rad_s = 2.0 * M_PI / 60.0;
  ASSERT_EQ(validate(config), "");
  CanMaster m(config, *master_end);
  kiwi_can_frame_t f{};
  kiwi_co_heartbeat_encode(&f, 5, KIWI_CO_NMT_STATE_OPERATIONAL);
  drive_end->send(f);
  f = kiwi_can_frame_t{};
  f.id = 0x185;
  f.dlc = 6;
  kiwi_co_put_u16(&f.data[0], 0x0627);  // Operation enabled
  kiwi_co_put_u32(&f.data[2], static_cast<std::uint32_t>(-955));  // rpm
  drive_end->send(f);
  kiwi_can_frame_t p{};
  p.id = 0x285;
  p.dlc = 4;
  kiwi_co_put_u32(&p.data[0], 4096u * 20u);  // one wheel turn
  drive_end->send(p);
  m.poll(0.0);
  EXPECT_NEAR(m.wheel(0).motor_speed_rad_s, -955.0 * 2.0 * M_PI / 60.0, 1e-9);
  EXPECT_NEAR(m.wheel(0).position_rad, 2.0 * M_PI, 1e-9);
  EXPECT_EQ(m.rxCounters().used, 3u);
  const double ref = 100.0 / 20.0 * 0.05;  // 100 rad/s at the motor = 954.93 rpm
  m.sendCycle(0.001, &ref);
  kiwi_can_frame_t out;
  bool found = false;
  while (drive_end->receive(out, std::chrono::microseconds(0)) == can::Status::kOk)
    if (out.id == 0x205) {
      found = true;
      ASSERT_EQ(out.dlc, 6u);
      EXPECT_EQ(kiwi_co_get_u16(&out.data[0]), 0x000Fu);
      EXPECT_EQ(kiwi_co_u32_to_i32(kiwi_co_get_u32(&out.data[2])), 955);
    }
  EXPECT_TRUE(found);
  // a kiwi frame length is not this layout
  f.dlc = 8;
  drive_end->send(f);
  m.poll(0.002);
  EXPECT_EQ(m.rxCounters().bad_dlc, 1u);
}

TEST(Cia402Profile, VelocityUnitIsValidated) {
  MasterConfig c = cia402Config();
  c.scaling[1].velocity_unit_rad_s = 0.0;
  EXPECT_EQ(validate(c), "scaling[1].velocity_unit_rad_s: must be within 1e-9..1000 rad/s per unit (got 0)");
  c = kiwi_test::rigMasterConfig();
  c.scaling[0].velocity_unit_rad_s = 0.1047;
  EXPECT_EQ(validate(c),
            "scaling[0].velocity_unit_rad_s: the kiwi profile's 0x60FF is 0.001 rad/s (set the cia402 profile for "
            "another unit) (got 0.1047)");
}

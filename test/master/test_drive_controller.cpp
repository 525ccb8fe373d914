// DriveController (the node's cycle, ROS-free) with CanMaster and three firmware
// amplifiers on an InProcessBus, lockstep at 1 kHz.
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/mass_properties.hpp"
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/master/drive_controller.hpp"
#include "support/amplifier_rig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

using namespace kiwi_controller;
using namespace kiwi_controller::master;

namespace {

struct Loop {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> master_end = bus.connect();
  std::unique_ptr<can::Transport> amplifiers_end = bus.connect();
  std::unique_ptr<sim::AmplifierBank> rig;
  RobotModel model;
  std::unique_ptr<CanMaster> master;
  std::unique_ptr<DriveController> controller;
  CommandSlot slot;
  double now_s = 0.0;
  std::vector<CycleResult> history;

  explicit Loop(double rate_hz = 1000.0, const MasterConfig* commissioned = nullptr) {
    rig = kiwi_test::rigAmplifiers(*amplifiers_end);
    auto built = buildRobotModel(kiwi_test::rigRobotParams());
    EXPECT_TRUE(built.ok()) << built.error;
    model = built.model;
    if (commissioned) {
      // The start-up's SDO commissioning (profile mapping, TPDO2 divider), lockstep at 1 kHz.
      DriveCommissioner c(*commissioned, CommissioningConfig{});
      kiwi_can_frame_t f;
      for (int k = 0; k < 5000 && !c.finished(); ++k, now_s += 0.001) {
        c.step(now_s);
        while (c.nextFrame(f)) master_end->send(f);
        rig->step();
        while (master_end->receive(f, std::chrono::microseconds(0)) == can::Status::kOk) c.onFrame(f, now_s);
      }
      while (c.nextFrame(f)) master_end->send(f);
      EXPECT_TRUE(c.ok()) << c.error();
    }
    master = std::make_unique<CanMaster>(commissioned ? *commissioned : kiwi_test::rigMasterConfig(), *master_end);
    DriveControllerConfig c;
    c.control_rate_hz = rate_hz;
    controller = std::make_unique<DriveController>(model, c, *master);
  }
  void command(double vx, double vy, double wz) { slot.write(Twist(vx, vy, wz), now_s); }
  void cycle() {
    controller->cycle(now_s, slot.read());
    history.push_back(controller->result());
    rig->step(static_cast<int>(std::lround(controller->period_s() / 0.001)));
    now_s += controller->period_s();
  }
  void run(double seconds) {
    const long n = std::lround(seconds / controller->period_s());
    for (long k = 0; k < n; ++k) cycle();
  }
  bool runUntil(double seconds, const std::function<bool()>& done) {
    const long n = std::lround(seconds / controller->period_s());
    for (long k = 0; k < n; ++k) {
      cycle();
      if (done()) return true;
    }
    return false;
  }
  // Keeps a command stream alive (as a planner at 1 kHz would) while running.
  void drive(double vx, double vy, double wz, double seconds) {
    const long n = std::lround(seconds / controller->period_s());
    for (long k = 0; k < n; ++k) {
      command(vx, vy, wz);
      cycle();
    }
  }
};

double maxAbs(const WheelVector& v) { return v.cwiseAbs().maxCoeff(); }

}  // namespace

TEST(DriveController, AbsurdCommandBoundIsTenTimesTheRobotsTopSpeed) {
  Loop l;
  // Kiwi with 1 m/s rims at r = 0.3 m: top linear speed 2/√3 m/s (thesis eq. 13),
  // top angular speed 1/0.3 rad/s.
  EXPECT_NEAR(l.controller->maxLinearSpeed_mps(), 2.0 / std::sqrt(3.0), 1e-3);
  EXPECT_NEAR(l.controller->maxAngularSpeed_radps(), 1.0 / 0.3, 1e-9);
  EXPECT_EQ(l.controller->rejectCommand(Twist(1.0, 0.5, 1.0)), nullptr);
  EXPECT_EQ(l.controller->rejectCommand(Twist(11.0, 0.0, 0.0)), nullptr);  // 11 < 11.547
  EXPECT_STREQ(l.controller->rejectCommand(Twist(NAN, 0, 0)), "not finite (NaN or Inf)");
  EXPECT_STREQ(l.controller->rejectCommand(Twist(0, 0, INFINITY)), "not finite (NaN or Inf)");
  EXPECT_STREQ(l.controller->rejectCommand(Twist(8.2, 8.2, 0)), "linear speed beyond the absurd-command bound");
  EXPECT_STREQ(l.controller->rejectCommand(Twist(0, 0, -33.4)), "angular speed beyond the absurd-command bound");
}

TEST(DriveController, WaitsForACommandSentAfterTheDrivesAreReady) {
  Loop l;
  l.command(0.3, 0, 0);  // before the bus is operational: must not drive
  ASSERT_TRUE(l.runUntil(0.1, [&] { return l.master->allOperational(); }));
  l.run(0.05);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kWaitingForCommand);
  EXPECT_EQ(maxAbs(l.controller->result().limiter.wheel_speeds_mps), 0.0);
  l.drive(0.3, 0, 0, 0.01);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kDriving);
  EXPECT_GT(maxAbs(l.controller->result().limiter.wheel_speeds_mps), 0.0);
}

TEST(DriveController, SendsTheLimitersWheelReferencesAndIntegratesOdometry) {
  Loop l;
  ASSERT_TRUE(l.runUntil(0.1, [&] { return l.master->allOperational(); }));
  l.drive(0.4, 0.0, 0.0, 2.0);
  const CycleResult& r = l.controller->result();
  EXPECT_EQ(r.mode, DriveMode::kDriving);
  EXPECT_TRUE(r.feedback_fresh);
  EXPECT_FALSE(r.measured_from_feedback);  // tracking within tolerance
  EXPECT_NEAR(r.feedback_twist.x(), 0.4, 0.005);
  // Steady state: the limited twist is the request; wheel i's reference J_i·q̇, and the
  // frame carries exactly that in mrad/s.
  EXPECT_NEAR(r.limiter.limited_twist.x(), 0.4, 1e-9);
  WheelVector expected(3);
  inverseKinematics(l.model, r.limiter.limited_twist, expected);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(l.master->wheel(i).reference_rim_speed_mps, expected[i], 1e-12);
    EXPECT_EQ(l.master->wheel(i).target_mrad_s_sent,
              std::lround(expected[i] / kiwi_test::kRigWheelRadius_m * kiwi_test::kRigGearRatio * 1000.0));
  }
  // Wheel 1 at (0, 0.3) drives along +x: all of v_x; wheels 2, 3 −v_x/2.
  EXPECT_NEAR(expected[0], 0.4, 1e-12);
  EXPECT_NEAR(expected[1], -0.2, 1e-12);
  // Odometry: the robot's path from the motor angles (the plant's truth): the wheels are
  // unconstrained motors here, so the truth is FK of the motors' own displacements.
  WheelVector ds(3);
  for (int i = 0; i < 3; ++i)
    ds[i] = l.rig->wheelAngle_rad(i) / kiwi_test::kRigGearRatio * kiwi_test::kRigWheelRadius_m;
  const Twist truth = forwardKinematics(l.model, ds);
  const Odometry& odom = l.controller->odometry();
  EXPECT_NEAR(odom.x_m, truth.x(), 0.002);
  EXPECT_NEAR(odom.y_m, truth.y(), 0.002);
  // … and the commanded path (the integral of the limited twist) less the servo lag.
  double commanded_x_m = 0.0;
  for (const auto& h : l.history) commanded_x_m += h.limiter.limited_twist.x() * l.controller->period_s();
  EXPECT_NEAR(odom.x_m, commanded_x_m, 0.01);
  EXPECT_LT(commanded_x_m, 0.8);  // the ramp: 2 s at 0.4 m/s less the acceleration phase
  EXPECT_NEAR(odom.twist.x(), 0.4, 0.01);
}

TEST(DriveController, StaleCommandBrakesAtTheLimitersDecelerationToZero) {
  Loop l;
  ASSERT_TRUE(l.runUntil(0.1, [&] { return l.master->allOperational(); }));
  l.drive(0.5, 0.0, 0.0, 1.5);
  const double last_command_s = l.now_s - l.controller->period_s();
  ASSERT_NEAR(l.controller->result().limiter.limited_twist.x(), 0.5, 1e-9);
  const std::size_t before = l.history.size();
  ASSERT_TRUE(l.runUntil(1.0, [&] { return l.controller->result().mode == DriveMode::kTimeoutStop; }));
  // Not before 0.5 s without a command, and within one period after.
  EXPECT_GT(l.controller->result().time_s - last_command_s, 0.5);
  EXPECT_LE(l.controller->result().time_s - last_command_s, 0.5 + 0.0011);
  for (std::size_t k = before; k + 1 < l.history.size(); ++k) EXPECT_EQ(l.history[k].mode, DriveMode::kDriving);
  const std::size_t stop_begin = l.history.size() - 1;
  l.run(1.0);
  // Every stop cycle requested zero, and its deceleration is the limiter's, not a jump.
  double max_decel = 0.0;
  for (std::size_t k = stop_begin; k < l.history.size(); ++k) {
    EXPECT_EQ(l.history[k].requested_twist, Twist::Zero());
    max_decel = std::max(max_decel, -l.history[k].limiter.limited_accel.x());
  }
  EXPECT_GT(max_decel, 0.5);  // a real brake, m/s²
  EXPECT_LT(max_decel, 0.26 * 0.58 * 9.81 * 1.5);  // within friction (with load transfer margin)
  EXPECT_EQ(maxAbs(l.controller->result().limiter.wheel_speeds_mps), 0.0);
  EXPECT_NEAR(l.rig->wheelSpeed_rad_s(0), 0.0, 1.0);
}

TEST(DriveController, FaultStopsAllWheelsAndResumesOnlyOnAFreshCommand) {
  Loop l;
  ASSERT_TRUE(l.runUntil(0.1, [&] { return l.master->allOperational(); }));
  l.drive(0.0, 0.4, 0.0, 1.5);
  const double speed_before = maxAbs(l.controller->result().limiter.wheel_speeds_mps);
  ASSERT_GT(speed_before, 0.3);
  l.rig->overrideCurrentSensor(0, 10.0f);  // over-current on wheel 1
  // The rig's motors are not coupled through a robot body; this damping stands in for the
  // floor dragging the unpowered wheel along with the others (time constant 30 ms).
  l.rig->rotor(0).viscous_Nm_s_per_rad = 1e-3;
  const std::size_t fault_begin = l.history.size();
  // Keep commanding during the fault: the commands must not drive.
  bool stopped = false;
  for (int k = 0; k < 1500; ++k) {
    l.drive(0.0, 0.4, 0.0, 0.001);
    if (maxAbs(l.controller->result().limiter.wheel_speeds_mps) == 0.0) stopped = true;
  }
  EXPECT_TRUE(stopped);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kFaultStop);
  // Controlled: references fall by at most the friction-limited deceleration per cycle.
  double max_step = 0.0;
  for (std::size_t k = fault_begin + 1; k < l.history.size(); ++k)
    max_step = std::max(max_step, (l.history[k].limiter.wheel_speeds_mps - l.history[k - 1].limiter.wheel_speeds_mps)
                                      .cwiseAbs()
                                      .maxCoeff());
  EXPECT_LT(max_step, 0.005);  // < 5 m/s² at the rim
  EXPECT_GT(max_step, 0.0);
  // Cause gone: the master resets the amplifier, the bus is operational, the robot
  // still holds until a command newer than the recovery arrives.
  l.rig->releaseCurrentSensor(0);
  ASSERT_TRUE(l.runUntil(1.0, [&] { return l.master->allOperational(); }));
  l.run(0.2);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kFaultStop);
  EXPECT_EQ(maxAbs(l.controller->result().limiter.wheel_speeds_mps), 0.0);
  l.drive(0.0, 0.4, 0.0, 0.05);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kDriving);
  EXPECT_GT(maxAbs(l.controller->result().limiter.wheel_speeds_mps), 0.0);
}

TEST(CommandSlot, ReadsTheLatestWriteWithItsSequence) {
  CommandSlot slot;
  EXPECT_EQ(slot.read().sequence, 0u);
  slot.write(Twist(0.1, 0.2, 0.3), 5.0);
  slot.write(Twist(0.4, 0.5, 0.6), 6.0);
  const CommandSlot::Command c = slot.read();
  EXPECT_EQ(c.sequence, 2u);
  EXPECT_EQ(c.twist, Twist(0.4, 0.5, 0.6));
  EXPECT_EQ(c.receipt_time_s, 6.0);
}

namespace {

// The rig robot carrying 20 kg at (0, 0, 0.8) in base_link: 57 kg, the CoG raised to 28.95/57 m.
RobotModel withTopPayload(const RobotParams& base) {
  RigidBody robot;
  robot.mass_kg = base.mass_kg;
  robot.com_m = base.cog_m;
  robot.inertia_about_com_kgm2 = Eigen::Vector3d(12.0, 12.0, base.inertia_z_kgm2).asDiagonal();
  RigidBody payload;
  payload.mass_kg = 20.0;
  Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
  at.translation() = Eigen::Vector3d(0.0, 0.0, 0.8);
  PayloadSet set;
  EXPECT_EQ(set.set("base_link", payload, at), "");
  const RobotModelResult built = buildRobotModel(applyMassProperties(base, set.addTo(robot)));
  EXPECT_TRUE(built.ok()) << built.error;
  return built.model;
}

}  // namespace

TEST(DriveController, ModelSwitchWhoseTwistIsNotHoldableBrakesInsideTheNewSpace) {
  Loop l;
  const RobotModel heavy = withTopPayload(l.model.params);
  EXPECT_NEAR(heavy.params.mass_kg, 57.0, 1e-12);
  EXPECT_NEAR(heavy.params.cog_m.z(), 28.95 / 57.0, 1e-12);
  // (0.8 m/s, 0, 1 rad/s): holdable with the rig robot, not with the payload on top.
  const Twist turn(0.8, 0.0, 1.0);
  const double usable = l.model.params.usableFriction();
  const double before = turningReserve(l.model, turn, usable);
  const double after = turningReserve(heavy, turn, usable);
  EXPECT_NEAR(before, 1.0098, 1e-4);
  EXPECT_NEAR(after, 0.9551, 1e-4);
  ASSERT_TRUE(l.runUntil(0.1, [&] { return l.master->allOperational(); }));
  // The ramp slows near the turning boundary: within 1 mm/s after 8 s.
  l.drive(turn.x(), turn.y(), turn.z(), 8.0);
  ASSERT_NEAR((l.controller->result().limiter.limited_twist - turn).norm(), 0.0, 1e-3);
  EXPECT_TRUE(l.controller->result().limiter.reserves.zero_accel_feasible);

  // Between two cycles: the next one limits with the heavy model.
  l.controller->setModel(heavy);
  EXPECT_EQ(&l.controller->model(), &heavy);
  l.command(turn.x(), turn.y(), turn.z());
  l.cycle();
  const CycleResult& first = l.controller->result();
  // The twist is no longer holdable: the controller requests a stop, and the limiter brakes
  // with the largest safe deceleration of the new space (projected: 0 is outside it).
  EXPECT_TRUE(first.braking_to_holdable);
  EXPECT_EQ(first.requested_twist, Twist::Zero());
  EXPECT_FALSE(first.limiter.reserves.zero_accel_feasible);
  EXPECT_TRUE(first.limiter.projected);
  EXPECT_EQ(first.mode, DriveMode::kDriving);
  EXPECT_LE(l.controller->workspace().acceleration_space.violation(first.limiter.limited_accel), 1e-9);
  EXPECT_LT(first.limiter.limited_twist.norm(), turn.norm());
  // Within 0.5 s the twist is holdable in the new model and the command is back; from then on
  // every twist stays holdable, below the request scaled by the new turning reserve.
  int braking_cycles = 1;
  while (l.controller->result().braking_to_holdable && braking_cycles < 500) {
    l.command(turn.x(), turn.y(), turn.z());
    l.cycle();
    EXPECT_LE(l.controller->workspace().acceleration_space.violation(l.controller->result().limiter.limited_accel), 1e-9);
    if (l.controller->result().braking_to_holdable) ++braking_cycles;
  }
  // 67 cycles here (deterministic lockstep): a real braking phase, well within the bound.
  EXPECT_GT(braking_cycles, 10);
  EXPECT_LT(braking_cycles, 100);
  EXPECT_GE(turningReserve(heavy, l.controller->result().measured_twist, usable), 1.0 - 1e-9);
  const double error_at_resume = (l.controller->result().limiter.limited_twist - after * turn).norm();
  double lowest_reserve = kUnbounded;
  for (int k = 0; k < 3000; ++k) {
    l.command(turn.x(), turn.y(), turn.z());
    l.cycle();
    const CycleResult& r = l.controller->result();
    EXPECT_FALSE(r.braking_to_holdable);
    EXPECT_LE(l.controller->workspace().acceleration_space.violation(r.limiter.limited_accel), 1e-9);
    lowest_reserve = std::min(lowest_reserve, turningReserve(heavy, r.limiter.limited_twist, usable));
  }
  EXPECT_GE(lowest_reserve, 1.0 - 1e-9);
  // The braking's direction is the projection's, not the twist's: the robot resumes off the
  // commanded direction (≈ 0.06 away) and the ramp closes in on after · turn slowly.
  const double error_after_3s = (l.controller->result().limiter.limited_twist - after * turn).norm();
  EXPECT_LT(error_after_3s, error_at_resume);
  std::printf("braking %d cycles; distance to the scaled command %.5f at resume, %.5f 3 s later\n", braking_cycles,
              error_at_resume, error_after_3s);
  // Back to the light model: it holds the twist, the command goes on without braking.
  l.controller->setModel(l.model);
  l.command(turn.x(), turn.y(), turn.z());
  l.cycle();
  EXPECT_FALSE(l.controller->result().braking_to_holdable);
  EXPECT_EQ(l.controller->result().requested_twist, turn);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kDriving);
}

TEST(DriveController, SupportStopBrakesToZeroAndNeedsACommandReceivedAfterIt) {
  Loop l;
  ASSERT_TRUE(l.runUntil(0.1, [&] { return l.master->allOperational(); }));
  l.drive(0.4, 0.0, 0.0, 1.5);
  EXPECT_NEAR(l.controller->result().limiter.limited_twist.x(), 0.4, 1e-9);
  l.controller->setSupportStop(true, l.now_s);
  EXPECT_TRUE(l.controller->supportStop());
  // The command stream goes on, the robot stops: no more than v / a_min, a_min the smallest
  // deceleration along -x in the robot's space at rest (slip-limited, ≥ 0.5 m/s² here).
  l.drive(0.4, 0.0, 0.0, 0.01);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kSupportStop);
  EXPECT_STREQ(toString(DriveMode::kSupportStop), "CoG outside the support polygon: stop");
  EXPECT_DOUBLE_EQ(l.controller->result().requested_twist.norm(), 0.0);
  ASSERT_TRUE(l.runUntil(0.8, [&] {
    l.command(0.4, 0.0, 0.0);
    return l.controller->result().limiter.limited_twist.norm() < 1e-9;
  }));
  EXPECT_EQ(l.controller->result().mode, DriveMode::kSupportStop);
  // Back inside: commands sent before do not drive; one received after does.
  l.run(0.01);
  l.controller->setSupportStop(false, l.now_s);
  l.run(0.05);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kWaitingForCommand);
  EXPECT_EQ(maxAbs(l.controller->result().limiter.wheel_speeds_mps), 0.0);
  l.drive(0.4, 0.0, 0.0, 0.01);
  EXPECT_EQ(l.controller->result().mode, DriveMode::kDriving);
  EXPECT_GT(maxAbs(l.controller->result().limiter.wheel_speeds_mps), 0.0);
}

// TPDO2 on every 10th SYNC (the default feedback_tpdo2_divider, written by commissioning) in
// both profiles: TPDO1 still arrives every cycle, so supervision raises no fault and the
// feedback is fresh in every cycle; odometry takes each position when it comes (kiwi: TPDO1;
// cia402: TPDO2, so one update per 10 cycles) and ends on the encoders' truth.
TEST(DriveController, Tpdo2EveryTenthSyncIsNoMissingFeedbackAndOdometryFollowsTheEncoders) {
  for (DriveProfile profile : {DriveProfile::kKiwi, DriveProfile::kCia402}) {
    SCOPED_TRACE(toString(profile));
    MasterConfig config = kiwi_test::rigMasterConfig();
    config.profile = profile;
    ASSERT_EQ(config.tpdo2_sync_divider, 10);
    Loop l(1000.0, &config);
    ASSERT_TRUE(l.runUntil(0.2, [&] { return l.master->allOperational(); }));
    // Operational needs TPDO1 only: the first position of cia402 (the 10th SYNC after NMT
    // start) may come later, and starts the odometry.
    l.run(0.02);
    ASSERT_GT(l.master->wheel(0).position_count, 0u);
    const std::uint32_t tpdo1_before = l.master->wheel(0).tpdo1_count, tpdo2_before = l.master->wheel(0).tpdo2_count;
    const std::uint32_t updates_before = l.controller->odometry().updates;
    const std::size_t from = l.history.size();
    l.drive(0.3, 0.2, 0.0, 1.5);
    for (std::size_t k = from; k < l.history.size(); ++k) {
      ASSERT_EQ(l.history[k].bus_state, BusState::kOperational) << "cycle " << k;
      ASSERT_TRUE(l.history[k].feedback_fresh) << "cycle " << k;
      ASSERT_EQ(l.history[k].mode, DriveMode::kDriving) << "cycle " << k;
    }
    for (int i = 0; i < 3; ++i) EXPECT_EQ(l.master->wheel(i).faults, kFaultNone);
    const int cycles = static_cast<int>(l.history.size() - from);
    EXPECT_EQ(cycles, 1500);
    EXPECT_EQ(static_cast<int>(l.master->wheel(0).tpdo1_count - tpdo1_before), cycles);
    EXPECT_EQ(static_cast<int>(l.master->wheel(0).tpdo2_count - tpdo2_before), cycles / 10);
    const int updates = static_cast<int>(l.controller->odometry().updates - updates_before);
    EXPECT_EQ(updates, profile == DriveProfile::kKiwi ? cycles : cycles / 10);
    // Settle to the next position sample, then compare with the encoders (pure translation:
    // the pose is FK of the total wheel travel).
    l.drive(0.3, 0.2, 0.0, 0.01);
    WheelVector ds(3);
    for (int i = 0; i < 3; ++i)
      ds[i] = l.rig->wheelAngle_rad(i) / kiwi_test::kRigGearRatio * kiwi_test::kRigWheelRadius_m;
    const Twist truth = forwardKinematics(l.model, ds);
    const Odometry& odom = l.controller->odometry();
    EXPECT_GT(truth.x(), 0.3);
    EXPECT_NEAR(odom.x_m, truth.x(), 0.004);
    EXPECT_NEAR(odom.y_m, truth.y(), 0.004);
    EXPECT_NEAR(odom.yaw_rad, truth.z(), 0.004);
    EXPECT_NEAR(odom.twist.x(), 0.3, 0.01);
    EXPECT_NEAR(odom.twist.y(), 0.2, 0.01);
  }
}

// The friction in use changes between two cycles (a friction estimate, a live setting): the
// next cycle's limits, force budget and holdable check use it; model() stays the caller's.
TEST(DriveController, FrictionInUseSwitchesBetweenCyclesAndBrakesToHoldableOnADecrease) {
  Loop l;
  ASSERT_TRUE(l.runUntil(0.1, [&] { return l.master->allOperational(); }));
  const Twist turn(0.8, 0.0, 1.0);
  l.drive(turn.x(), turn.y(), turn.z(), 8.0);
  ASSERT_NEAR((l.controller->result().limiter.limited_twist - turn).norm(), 0.0, 1e-3);
  // Without a change: the model itself, today's numbers.
  EXPECT_EQ(&l.controller->limitModel(), &l.model);
  EXPECT_DOUBLE_EQ(l.controller->result().friction_in_use, l.model.params.friction_coefficient);
  EXPECT_DOUBLE_EQ(l.controller->result().friction_safety, l.model.params.friction_safety);

  const double mu = 0.85 * l.model.params.friction_coefficient;
  const double safety = l.model.params.friction_safety;
  EXPECT_LT(turningReserve(l.model, turn, mu * safety), 1.0);  // not holdable at the lower μ
  l.controller->setFriction(mu, safety);
  l.command(turn.x(), turn.y(), turn.z());
  l.cycle();
  const CycleResult& first = l.controller->result();
  EXPECT_EQ(&l.controller->model(), &l.model);
  EXPECT_NE(&l.controller->limitModel(), &l.model);
  EXPECT_DOUBLE_EQ(l.controller->limitModel().params.friction_coefficient, mu);
  EXPECT_DOUBLE_EQ(first.friction_in_use, mu);
  EXPECT_TRUE(first.braking_to_holdable);
  EXPECT_EQ(first.requested_twist, Twist::Zero());
  // The force budget's clamp uses fraction · μ in use.
  WheelForceBudget expected;
  wheelForceBudget(l.controller->limitModel(), first.measured_twist, first.limiter.limited_accel,
                   DriveControllerConfig{}.force_limit_friction_fraction * mu, expected);
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(first.force_budget.max_force_N[i], expected.max_force_N[i]);
    EXPECT_DOUBLE_EQ(first.force_budget.min_force_N[i], expected.min_force_N[i]);
  }
  int braking_cycles = 1;
  while (l.controller->result().braking_to_holdable && braking_cycles < 500) {
    l.command(turn.x(), turn.y(), turn.z());
    l.cycle();
    EXPECT_LE(l.controller->workspace().acceleration_space.violation(l.controller->result().limiter.limited_accel), 1e-9);
    if (l.controller->result().braking_to_holdable) ++braking_cycles;
  }
  // 215 cycles here (deterministic lockstep, 1 kHz): a real braking phase, within 0.5 s.
  EXPECT_GT(braking_cycles, 50);
  EXPECT_LT(braking_cycles, 500);
  EXPECT_GE(turningReserve(l.model, l.controller->result().measured_twist, mu * safety), 1.0 - 1e-9);
  // Back to the model's μ: the model itself again, an increase never brakes.
  l.controller->setFriction(0.0, 0.0);
  l.command(turn.x(), turn.y(), turn.z());
  l.cycle();
  EXPECT_EQ(&l.controller->limitModel(), &l.model);
  EXPECT_FALSE(l.controller->result().braking_to_holdable);
  EXPECT_DOUBLE_EQ(l.controller->result().friction_in_use, l.model.params.friction_coefficient);
}

// A model switch while a friction is set: the copy follows the new model (mass), keeps the μ.
TEST(DriveController, FrictionInUseFollowsAModelSwitch) {
  Loop l;
  const RobotModel heavy = withTopPayload(l.model.params);
  ASSERT_TRUE(l.runUntil(0.1, [&] { return l.master->allOperational(); }));
  l.controller->setFriction(0.2, 0.5);
  l.cycle();
  EXPECT_NEAR(l.controller->limitModel().params.mass_kg, l.model.params.mass_kg, 1e-12);
  l.controller->setModel(heavy);
  l.cycle();
  EXPECT_EQ(&l.controller->model(), &heavy);
  EXPECT_NEAR(l.controller->limitModel().params.mass_kg, 57.0, 1e-12);
  EXPECT_DOUBLE_EQ(l.controller->limitModel().params.friction_coefficient, 0.2);
  EXPECT_DOUBLE_EQ(l.controller->limitModel().params.friction_safety, 0.5);
  EXPECT_DOUBLE_EQ(l.controller->limitModel().params.usableFriction(), 0.1);
}

// With an estimator: where the IMU contradicts the wheels (here: the IMU says the body stands
// still while the wheels turn it at up to 1 rad/s, every wheel slipping), the odometry
// integrates the IMU's twist instead of the encoders', so the pose does not turn with them.
TEST(DriveController, OdometryIntegratesTheImuTwistWhereTheWheelsSlip) {
  Loop l;
  estimation::FrictionSettings fs;
  fs.friction_coefficient = l.model.params.friction_coefficient;
  fs.friction_safety = l.model.params.friction_safety;
  fs.friction_recovery_rate_per_s = 0.02;
  fs.friction_estimation = false;  // the limits keep the configured μ: only the odometry is under test
  estimation::SlipEstimator est(l.model, estimation::EstimatorConfig{}, fs);
  l.controller->setEstimator(&est);
  estimation::ImuSample still;
  still.specific_force_mps2 = {0.0, 0.0, 9.81};
  auto cycleWithImu = [&](int k) {
    if (k % 5 == 0) {
      still.stamp_s = l.now_s;
      est.addSample(still, l.now_s);
    }
    l.cycle();
  };
  int k = 0;
  for (; k < 2000; ++k) cycleWithImu(k);  // 2 s still: armed (still_warmup_s 1.5 s)
  ASSERT_TRUE(l.master->allOperational());
  EXPECT_EQ(est.status().imu, estimation::ImuState::kOk);
  EXPECT_FALSE(est.status().slip_detected);
  const double yaw0 = l.controller->odometry().yaw_rad;
  const double wheel0 = l.master->wheel(0).position_rad;
  int aided = 0;
  for (int end = k + 1500; k < end; ++k) {
    l.command(0.0, 0.0, 1.0);
    cycleWithImu(k);
    aided += l.controller->result().odometry_aided ? 1 : 0;
  }
  // The wheels turned the encoders' robot by 0.78 rad (wheel 1's rim travelled R·θ).
  const double encoder_yaw = (l.master->wheel(0).position_rad - wheel0) * l.model.params.wheels[0].radius_m /
                             l.model.base_radius_m;
  EXPECT_GT(std::abs(encoder_yaw), 0.7);
  EXPECT_TRUE(est.status().slip_detected);
  EXPECT_EQ(est.status().slipping_wheels, 0x7u);  // a pure turn: every wheel
  EXPECT_GT(aided, 1200);  // 1257: all but the ramp up to the threshold's 0.05 m/s of rim speed
  // Only the steps before the first candidate entered the pose: 0.0207 rad of the 0.78.
  EXPECT_LT(std::abs(l.controller->odometry().yaw_rad - yaw0), 0.03);
  // A turning body that does not accelerate says μ̂ ≈ 0 (at its floor); not used (estimation off).
  EXPECT_DOUBLE_EQ(est.status().friction_estimate, 0.02);
  EXPECT_DOUBLE_EQ(l.controller->result().friction_in_use, l.model.params.friction_coefficient);
  std::printf("[ measured ] encoder yaw %.3f rad, odometry yaw %.4f rad, %d of 1500 cycles aided\n", encoder_yaw,
              l.controller->odometry().yaw_rad - yaw0, aided);
}

TEST(DriveController, WarmUpBetweenCyclesChangesNothingTheCyclesComputeOrSend) {
  // Two identical rigs; one warms up before every cycle (as the node's loop does in its
  // busy-wait). Through a ramp, a turn and a stop, every cycle's limited twist, wheel
  // references, force budget and odometry are bit for bit the same.
  Loop a, b;
  for (Loop* l : {&a, &b}) ASSERT_TRUE(l->runUntil(0.1, [&] { return l->master->allOperational(); }));
  const Twist phases[3] = {Twist(0.5, -0.2, 0.0), Twist(0.3, 0.3, 1.5), Twist(0.0, 0.0, 0.0)};
  const int phase_cycles[3] = {400, 400, 2000};
  int cycles = 0;
  for (int phase = 0; phase < 3; ++phase) {
    const Twist& t = phases[phase];
    for (int k = 0; k < phase_cycles[phase]; ++k, ++cycles) {
      a.command(t.x(), t.y(), t.z());
      b.command(t.x(), t.y(), t.z());
      b.controller->warmUp();
      a.cycle();
      b.cycle();
      const CycleResult &ra = a.controller->result(), &rb = b.controller->result();
      ASSERT_EQ(ra.limiter.limited_twist, rb.limiter.limited_twist) << "cycle " << cycles;
      ASSERT_EQ(ra.limiter.wheel_speeds_mps, rb.limiter.wheel_speeds_mps) << "cycle " << cycles;
      ASSERT_EQ(ra.force_budget.max_force_N, rb.force_budget.max_force_N) << "cycle " << cycles;
      ASSERT_EQ(ra.force_budget.min_force_N, rb.force_budget.min_force_N) << "cycle " << cycles;
      for (int i = 0; i < 3; ++i) ASSERT_EQ(a.master->wheel(i).target_mrad_s_sent, b.master->wheel(i).target_mrad_s_sent);
    }
  }
  EXPECT_EQ(a.controller->odometry().x_m, b.controller->odometry().x_m);
  EXPECT_EQ(a.controller->odometry().yaw_rad, b.controller->odometry().yaw_rad);
  // The run drove: the comparison is not of two robots standing still.
  EXPECT_GT(a.controller->odometry().distance_m, 0.2);
  EXPECT_EQ(a.controller->result().limiter.limited_twist, Twist::Zero());
}

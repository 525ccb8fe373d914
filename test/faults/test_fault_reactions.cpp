// Fault reactions of the node's master + DriveController against the simulated robot
// (three firmware amplifiers, rigid body with slip), in lockstep on simulated time.
// Every fault of docs/faults.md: its detection time, the stop, diagnostics state (the
// master's bus state and fault bits, which the node publishes), and the recovery.
#include "fault_rig.hpp"

#include <algorithm>
#include <cstdio>

using namespace kiwi_faults;
using kiwi_controller::master::BusState;
using kiwi_controller::master::DriveMode;

namespace {

const Twist kCruise(0.5, 0.0, 0.0);  // 0.5 m/s forward
// Stop margin over the core's braking distance v0²/(2 a_min): the velocity loops lag the
// braking references by ≈ 30 ms (0.5 m/s · 0.03 s = 15 mm) and the stop is detected at the
// next cycle (≤ 10 ms, 5 mm); 3 cm covers both with room.
constexpr double kStopMargin_m = 0.03;
// Every fault stop is held to the core's braking distance + kStopMargin_m: the silenced
// drive (heartbeat loss) still receives and brakes; an encoder fault or the RPDO watchdog
// start the firmware's ramp; an over-current (bridge open until re-enabled) and a
// restarting amplifier add what the unpowered wheel rolls while it is off (≤ v0 · time).

// The firmware's commissioned fault reaction on `wheel` (SimulatedRobot::amplifierConfigFor):
// ramp from `rim_speed_mps` at a_min, then the hold. Seconds.
double reactionDuration_s(const FaultRig& rig, int wheel, double rim_speed_mps) {
  const kiwi_servo_config_t& c = rig.robot_->amplifierConfig(wheel);
  const WheelParams& w = rig.model_.params.wheels[wheel];
  const double decel_mps2 = c.quick_stop_decel_rad_s2 * w.radius_m / rig.model_.params.motor.gear_ratio;
  return std::abs(rim_speed_mps) / decel_mps2 + 1e-3 * c.fault_reaction_hold_ms;
}

// The start of each fault test: driving `twist` for 2 s, then no more commands (driving
// may only resume on a fresh one), and the robot's state at that moment.
struct FaultStart {
  double t0;
  double v0;
  Eigen::Vector2d from;
};
FaultStart driveThenStopCommanding(FaultRig& rig, const Twist& twist = kCruise) {
  rig.startDriving(twist, 2.0);
  const FaultStart start{rig.now(), rig.speed(), rig.position()};
  rig.command(kCruise, false);
  return start;
}

// Lost feedback (TPDO1s stale after 5 periods) brakes: the mode leaves driving within
// 7 periods of t0 (+ one for the injection's phase within a cycle, + one to see it).
void expectBrakingAfterStaleFeedback(FaultRig& rig, double t0) {
  const double t_stop = rig.runUntil([&] { return rig.mode() != DriveMode::kDriving; }, 1.0);
  ASSERT_GT(t_stop, 0.0);
  EXPECT_LE(t_stop - t0, 7 * FaultRig::kPeriod_s + 1e-6);
}

// Drives at kCruise, then waits until the robot is at rest after `trigger` (which
// starts the fault); returns the distance travelled from the trigger to rest.
double stopDistanceAfter(FaultRig& rig, const std::function<void()>& trigger, double* speed_at_trigger) {
  *speed_at_trigger = rig.speed();
  const Eigen::Vector2d from = rig.position();
  trigger();
  EXPECT_GT(rig.runUntil([&] { return rig.atRest(); }, 4.0), 0.0) << "never came to rest";
  return (rig.position() - from).norm();
}

// After a fault has cleared: not driving without a fresh command (0.5 s of silence, at
// rest), then driving within one period of the first fresh command.
void expectFreshCommandRule(FaultRig& rig) {
  rig.command(kCruise, false);  // stop publishing; the last command stays in the slot
  rig.run(0.5);
  EXPECT_NE(rig.mode(), DriveMode::kDriving);
  EXPECT_EQ(rig.controller_.result().requested_twist.norm(), 0.0) << "the stale command was driven";
  rig.command(kCruise);
  const double t0 = rig.now();
  const double t = rig.runUntil([&] { return rig.mode() == DriveMode::kDriving; }, 0.1);
  ASSERT_GT(t, 0.0) << "no drive after a fresh command";
  EXPECT_LE(t - t0, FaultRig::kPeriod_s + 1e-6);
  rig.run(1.0);
  EXPECT_GT(rig.speed(), 0.4);
}

}  // namespace

TEST(FaultReactions, CmdVelTimeoutStopsWithinTheBrakingDistance) {
  FaultRig rig;
  rig.startDriving(kCruise, 2.0);
  double v0 = 0.0;
  double t_last = 0.0;
  const double d = stopDistanceAfter(rig, [&] {
    t_last = rig.now();
    rig.command(kCruise, false);
  }, &v0);
  // (the stop itself started at the timeout; the distance is from there)
  SCOPED_TRACE("v0 " + std::to_string(v0));
  EXPECT_GT(v0, 0.45);
  // Coasting at v0 for the 0.5 s timeout, then the braking distance + margin.
  EXPECT_LE(d, v0 * 0.5 + rig.brakingDistance(v0) + kStopMargin_m);
  EXPECT_EQ(rig.mode(), DriveMode::kTimeoutStop);
  EXPECT_LE(rig.max_reference_mps, 1.0 + 1e-9);
}

TEST(FaultReactions, HeartbeatLossStopsFaultsAndRecovers) {
  FaultRig rig;
  const FaultStart start = driveThenStopCommanding(rig);
  const double t0 = start.t0, v0 = start.v0;
  const Eigen::Vector2d from = start.from;
  rig.robot_->injectFault(fault("silence wheel=2 duration=1.0"));
  // The TPDO1s stop with the heartbeats: the controller brakes before the heartbeat timeout.
  expectBrakingAfterStaleFeedback(rig, t0);
  // Heartbeat timeout 0.3 s after the last heartbeat (period 0.1 s) → fault.
  const double t_fault = rig.runUntil([&] { return rig.master_.wheel(1).faults & master::kFaultHeartbeatLost; }, 1.0);
  ASSERT_GT(t_fault, 0.0);
  EXPECT_GE(t_fault - t0, 0.2 - 1e-6);
  EXPECT_LE(t_fault - t0, 0.3 + 0.1 + FaultRig::kPeriod_s + 1e-6);
  EXPECT_EQ(rig.mode(), DriveMode::kFaultStop);
  EXPECT_EQ(rig.master_.busState(), BusState::kFault);
  ASSERT_GT(rig.runUntil([&] { return rig.atRest(); }, 3.0), 0.0);
  EXPECT_LE((rig.position() - from).norm(), rig.brakingDistance(v0) + kStopMargin_m) << "v0 " << v0;
  // Heartbeats return at t0 + 1 s; the drive never left Operation enabled.
  const double t_ok = rig.runUntil([&] { return rig.master_.allOperational(); }, 2.0);
  ASSERT_GT(t_ok, 0.0);
  EXPECT_LE(t_ok - (t0 + 1.0), 0.1 + 2 * FaultRig::kPeriod_s + 1e-6);
  EXPECT_EQ(rig.mode(), DriveMode::kFaultStop);  // latched until a fresh command
  expectFreshCommandRule(rig);
  EXPECT_GT(rig.robot_->faultCounters().frames_silenced, 0u);
}

TEST(FaultReactions, OvercurrentEmcyStopsAndRecoversAfterFaultReset) {
  FaultRig rig;
  const FaultStart start = driveThenStopCommanding(rig);
  const double t0 = start.t0, v0 = start.v0;
  const Eigen::Vector2d from = start.from;
  rig.robot_->injectFault(fault("overcurrent wheel=1 duration=0.05"));
  const double t_fault = rig.runUntil([&] { return rig.mode() == DriveMode::kFaultStop; }, 1.0);
  ASSERT_GT(t_fault, 0.0);
  // Trip in the next PWM period, EMCY at once, read by the next cycle.
  EXPECT_LE(t_fault - t0, FaultRig::kPeriod_s + 2e-3);
  EXPECT_TRUE(rig.master_.wheel(0).faults & master::kFaultEmcy);
  EXPECT_EQ(rig.master_.wheel(0).last_emcy_code, KIWI_CO_EMCY_OVERCURRENT);
  // The cause ends at t0 + 0.05 s; the master's resets (every 0.2 s) are accepted once
  // it has, then the enable sequence (≤ 5 SYNCs). The robot keeps braking meanwhile:
  // the fault stop holds until a fresh command.
  const double t_ok = rig.runUntil([&] { return rig.master_.allOperational(); }, 2.0);
  ASSERT_GT(t_ok, 0.0);
  EXPECT_LE(t_ok - t0, 0.05 + 0.2 + 6 * FaultRig::kPeriod_s + 1e-6);
  ASSERT_GT(rig.runUntil([&] { return rig.atRest(); }, 3.0), 0.0);
  // Over-current opens the bridge at once (the power stage is in doubt): until the drive
  // is enabled again at t_ok its wheel's own motion goes unbraked (at most v0).
  const double d = (rig.position() - from).norm();
  EXPECT_LE(d, v0 * (t_ok - t0) + rig.brakingDistance(v0) + kStopMargin_m) << "v0 " << v0;
  std::printf("over-current: v0 %.3f m/s, stop %.3f m (braking distance %.3f m, bridge open %.3f s)\n", v0, d,
              rig.brakingDistance(v0), t_ok - t0);
  EXPECT_GE(rig.master_.wheel(0).fault_resets_sent, 1u);
  expectFreshCommandRule(rig);
}

TEST(FaultReactions, EncoderFaultRampsTheWheelOnBackEmfAndTheRobotStops) {
  FaultRig rig;
  const Twist turning(0.3, 0.3, 0.5);  // the worst stop measured: translating and turning
  const FaultStart start = driveThenStopCommanding(rig, turning);
  const double t0 = start.t0, v0 = start.v0;
  const Eigen::Vector2d from = start.from;
  const double rim_speed = rig.master_.wheel(2).rim_speed_mps;
  rig.robot_->injectFault(fault("encoder wheel=3 duration=0.3"));
  const double t_fault = rig.runUntil([&] { return rig.mode() == DriveMode::kFaultStop; }, 1.0);
  ASSERT_GT(t_fault, 0.0);
  EXPECT_LE(t_fault - t0, FaultRig::kPeriod_s + 2e-3);
  EXPECT_TRUE(rig.master_.wheel(2).fault_bits & KIWI_FAULT_ENCODER);
  EXPECT_EQ(rig.master_.wheel(2).last_emcy_code, KIWI_CO_EMCY_ENCODER);
  // Fault reaction active: the faulted wheel keeps its power stage and ramps at a_min on
  // its back-EMF speed while the limiter brakes the other two: all three brake.
  EXPECT_EQ(kiwi_servo_drive_state(&rig.robot_->amplifier(2)), KIWI_CO402_FAULT_REACTION_ACTIVE);
  EXPECT_TRUE(rig.robot_->motor(2).bridge_enabled);
  // The master still sends that drive the limiter's braking reference (not zero).
  rig.run(FaultRig::kPeriod_s);
  EXPECT_EQ(rig.master_.wheel(2).drive_state, KIWI_CO402_FAULT_REACTION_ACTIVE);
  EXPECT_GT(std::abs(rig.master_.wheel(2).reference_rim_speed_mps), 0.05);
  EXPECT_DOUBLE_EQ(rig.master_.wheel(2).reference_rim_speed_mps, rig.controller_.result().limiter.wheel_speeds_mps[2]);
  ASSERT_GT(rig.runUntil([&] { return rig.atRest(); }, 4.0), 0.0);
  const double d = (rig.position() - from).norm();
  // Turning at 0.5 rad/s: the stop along −(v, ω) is the bound (the bag tests' braking_distance).
  const double braking_m = rig.brakingDistanceAlongRay(turning);
  EXPECT_LE(d, braking_m + kStopMargin_m) << "v0 " << v0;
  std::printf("encoder fault: v0 %.3f m/s, stop %.3f m (braking distance along the ray %.3f m, eq. 56 %.3f m)\n", v0, d,
              braking_m, rig.brakingDistance(v0));
  // Standstill is held for the commissioned time, then the bridge opens (Fault); the
  // master's resets (every 0.2 s) are accepted from then on.
  const double reaction_s = reactionDuration_s(rig, 2, rim_speed);
  const double t_ok = rig.runUntil([&] { return rig.master_.allOperational(); }, reaction_s + 1.0);
  ASSERT_GT(t_ok, 0.0);
  EXPECT_GE(t_ok - t0, 1e-3 * rig.robot_->amplifierConfig(2).fault_reaction_hold_ms);
  EXPECT_LE(t_ok - t0, reaction_s + 0.2 + 6 * FaultRig::kPeriod_s + 1e-6);
  EXPECT_TRUE(rig.atRest());  // nothing rolled while the bridge opened
  expectFreshCommandRule(rig);
}

TEST(FaultReactions, AmplifierRestartMidRunIsAFaultAndReEnables) {
  FaultRig rig;
  const FaultStart start = driveThenStopCommanding(rig);
  const double t0 = start.t0, v0 = start.v0;
  const Eigen::Vector2d from = start.from;
  rig.robot_->injectFault(fault("restart wheel=3 off=0.2"));
  // Power gone: no TPDO1 → braking after the feedback timeout; boot-up at 0.2 s → fault.
  expectBrakingAfterStaleFeedback(rig, t0);
  const double t_fault = rig.runUntil([&] { return rig.master_.wheel(2).faults & master::kFaultRestarted; }, 1.0);
  ASSERT_GT(t_fault, 0.0);
  EXPECT_GE(t_fault - t0, 0.2 - 1e-6);
  EXPECT_LE(t_fault - t0, 0.2 + FaultRig::kPeriod_s + 1e-6);
  EXPECT_EQ(rig.mode(), DriveMode::kFaultStop);
  std::string why;
  rig.master_.describeFault(why);
  EXPECT_NE(why.find("wheel 3 (node 3): restarted"), std::string::npos) << why;
  // NMT start (retry 0.1 s), then Shutdown → Switch on → Enable (≤ 5 SYNCs).
  const double t_ok = rig.runUntil([&] { return rig.master_.allOperational(); }, 2.0);
  ASSERT_GT(t_ok, 0.0);
  EXPECT_LE(t_ok - t0, 0.2 + 0.1 + 8 * FaultRig::kPeriod_s + 1e-6);
  EXPECT_EQ(rig.robot_->faultCounters().restarts, 1u);
  ASSERT_GT(rig.runUntil([&] { return rig.atRest(); }, 4.0), 0.0);
  // While the amplifier is off nothing brakes the motion that turns only its wheel (at most
  // v0 for the 0.2 s); once it is enabled again all three brake: the braking distance.
  const double d = (rig.position() - from).norm();
  EXPECT_LE(d, v0 * 0.2 + rig.brakingDistance(v0) + kStopMargin_m) << "v0 " << v0;
  std::printf("restart: v0 %.3f m/s, stop %.3f m (braking distance %.3f m + %.3f m unpowered)\n", v0, d,
              rig.brakingDistance(v0), v0 * 0.2);
  expectFreshCommandRule(rig);
}

TEST(FaultReactions, BusOffIsAFaultTheWatchdogStopsTheDrivesAndTheyRecover) {
  FaultRig rig;
  const FaultStart start = driveThenStopCommanding(rig);
  const double t0 = start.t0, v0 = start.v0;
  const Eigen::Vector2d from = start.from;
  double reaction_s = 0.0;
  for (int i = 0; i < 3; ++i) reaction_s = std::max(reaction_s, reactionDuration_s(rig, i, rig.master_.wheel(i).rim_speed_mps));
  rig.faulty_.setBusOff(true);
  const double t_fault = rig.runUntil([&] { return rig.master_.transportFault() & master::kTransportBusOff; }, 1.0);
  ASSERT_GT(t_fault, 0.0);
  EXPECT_LE(t_fault - t0, FaultRig::kPeriod_s + 1e-6);
  EXPECT_EQ(rig.mode(), DriveMode::kFaultStop);
  std::string why;
  rig.master_.describeFault(why);
  EXPECT_EQ(why, "CAN transport: bus-off");
  // The master cannot reach the drives: their RPDO watchdog (100 ms) starts the fault
  // reaction, each wheel ramps to standstill at a_min and holds, and the robot stops
  // (before the reaction it kept the last references for the 100 ms).
  rig.run(0.1 + 2e-3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(kiwi_servo_drive_state(&rig.robot_->amplifier(i)), KIWI_CO402_FAULT_REACTION_ACTIVE) << "wheel " << i + 1;
    EXPECT_TRUE(rig.robot_->motor(i).bridge_enabled) << "wheel " << i + 1;
  }
  ASSERT_GT(rig.runUntil([&] { return rig.atRest(); }, 4.0), 0.0);
  const double d = (rig.position() - from).norm();
  EXPECT_LE(d, v0 * (0.1 + FaultRig::kPeriod_s) + rig.brakingDistance(v0) + kStopMargin_m) << "v0 " << v0;
  std::printf("bus-off: v0 %.3f m/s, stop %.3f m (braking distance %.3f m)\n", v0, d, rig.brakingDistance(v0));
  // After the hold every bridge opens (Fault); the robot stays at rest.
  const double t_open = rig.runUntil([&] {
    for (int i = 0; i < 3; ++i) if (rig.robot_->motor(i).bridge_enabled) return false;
    return true;
  }, reaction_s + 1.0);
  ASSERT_GT(t_open, 0.0);
  EXPECT_LE(t_open - t0, FaultRig::kPeriod_s + 0.1 + reaction_s + 2e-3);
  rig.run(0.2);
  EXPECT_TRUE(rig.atRest());
  rig.faulty_.setBusOff(false);  // CAN_ERR_RESTARTED
  const double t1 = rig.now();
  const double t_ok = rig.runUntil([&] { return rig.master_.allOperational(); }, 2.0);
  ASSERT_GT(t_ok, 0.0);
  // Fault reset (first edge at once), then the enable sequence.
  EXPECT_LE(t_ok - t1, 0.2 + 6 * FaultRig::kPeriod_s + 1e-6);
  expectFreshCommandRule(rig);
}

TEST(FaultReactions, SendErrorsInConsecutiveCyclesAreAFault) {
  FaultRig rig;
  const double t0 = driveThenStopCommanding(rig).t0;
  rig.faulty_.setSendErrors(true);
  const double t_fault = rig.runUntil([&] { return rig.master_.transportFault() & master::kTransportSendErrors; }, 1.0);
  ASSERT_GT(t_fault, 0.0);
  // Three failing cycles; the third's error is seen by the poll of the fourth.
  EXPECT_LE(t_fault - t0, 4 * FaultRig::kPeriod_s + 1e-6);
  EXPECT_GE(t_fault - t0, 2 * FaultRig::kPeriod_s - 1e-6);
  EXPECT_EQ(rig.mode(), DriveMode::kFaultStop);
  rig.run(0.02);  // 50 ms of refused frames in all: below the amplifiers' 100 ms watchdog
  rig.faulty_.setSendErrors(false);
  const double t1 = rig.now();
  const double t_ok = rig.runUntil([&] { return rig.master_.allOperational() && rig.master_.transportFault() == 0; }, 1.0);
  ASSERT_GT(t_ok, 0.0);
  EXPECT_LE(t_ok - t1, 2 * FaultRig::kPeriod_s + 1e-6);
  EXPECT_EQ(rig.mode(), DriveMode::kFaultStop);  // latched
  expectFreshCommandRule(rig);
}

// A lossy, duplicating or noisy bus within what CAN allows must not stop the robot:
// drive 3 s at 0.5 m/s through it, every cycle driving, speed held, odometry intact.
class LossyBus : public ::testing::TestWithParam<const char*> {};

TEST_P(LossyBus, KeepsDrivingAndCountsWhatItIgnores) {
  FaultRig rig;
  rig.startDriving(kCruise, 1.5);
  const master::RxCounters rx0 = rig.master_.rxCounters();
  const int cycles0 = rig.cycles_total, driving0 = rig.cycles_driving;
  const Eigen::Vector2d from = rig.position();
  const double odom_x0 = rig.controller_.odometry().x_m;
  rig.robot_->injectFault(fault(GetParam()));
  double min_speed = 1e9, max_speed = 0.0;
  const double end = rig.now() + 3.0;
  rig.runUntil([&] {
    min_speed = std::min(min_speed, rig.speed());
    max_speed = std::max(max_speed, rig.speed());
    return rig.now() >= end;
  }, 3.1);
  rig.run(0.02);  // the last junk frames in flight are read
  EXPECT_EQ(rig.cycles_driving - driving0, rig.cycles_total - cycles0) << "a cycle was not driving";
  EXPECT_EQ(rig.master_.busState(), BusState::kOperational);
  EXPECT_GT(min_speed, 0.45);
  EXPECT_LT(max_speed, 0.55);
  EXPECT_LE(rig.max_reference_mps, 1.0 + 1e-9);
  // Odometry (absolute encoder positions) is not fooled by lost or repeated TPDO1s.
  const double travelled = (rig.position() - from).norm();
  EXPECT_NEAR(rig.controller_.odometry().x_m - odom_x0, travelled, 0.02);
  const sim::SimulatedRobot::FaultCounters& f = rig.robot_->faultCounters();
  const master::RxCounters& rx = rig.master_.rxCounters();
  if (f.garbage_sent > 0) {
    EXPECT_EQ(rx.ignored() - rx0.ignored(), f.garbage_sent) << "every junk frame ignored and counted";
  } else {
    EXPECT_EQ(rx.ignored(), rx0.ignored());
  }
  EXPECT_GT(f.frames_dropped + f.frames_duplicated + f.garbage_sent, 100u) << "the injection did nothing";
}

INSTANTIATE_TEST_SUITE_P(Bus, LossyBus,
                         ::testing::Values("drop probability=0.05 duration=3", "duplicate probability=0.5 duration=3",
                                           "garbage rate=1000 duration=3"));

TEST(FaultCommandSyntax, ParsesAndRefusesWithOneLine) {
  sim::FaultCommand c;
  EXPECT_EQ(sim::parseFaultCommand("silence wheel=2 duration=1.5", c), "");
  EXPECT_EQ(c.wheel, 1);
  EXPECT_DOUBLE_EQ(c.duration_s, 1.5);
  EXPECT_EQ(sim::formatFaultCommand(c), "silence wheel=2 duration=1.5");
  EXPECT_EQ(sim::parseFaultCommand("restart wheel=1", c), "");
  EXPECT_DOUBLE_EQ(c.duration_s, 0.2);
  EXPECT_EQ(sim::parseFaultCommand("clear", c), "");
  EXPECT_EQ(sim::parseFaultCommand("silence wheel=4 duration=1", c), "wheel=4.000000: must be 1..3");
  EXPECT_EQ(sim::parseFaultCommand("silence wheel=1", c), "silence: missing duration=");
  EXPECT_EQ(sim::parseFaultCommand("drop probability=2 duration=1", c), "probability=2.000000: must be in [0, 1]");
  EXPECT_EQ(sim::parseFaultCommand("drop probability=nan duration=1", c), "probability=nan: not a finite number");
  EXPECT_EQ(sim::parseFaultCommand("melt wheel=1", c).substr(0, 20), "unknown fault 'melt'");
  EXPECT_EQ(sim::parseFaultCommand("garbage rate=10 duration=1 wheel=1", c), "garbage: unknown key 'wheel'");
  EXPECT_EQ(sim::parseFaultCommand("", c), "empty fault command");
}

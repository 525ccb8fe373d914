// Fault-aware braking (docs/node.md, Force limits; docs/faults.md) on the lockstep stack
// (fault_rig.hpp): a drive that recovers while its wheel still rolls — an over-current reset
// mid-stop while the teleop keeps publishing, as in the servo-fault bag — is enabled by a frame
// that carries the plan's target and its force budget, so no wheel slips, the re-enabled one
// included. Before, the enabling frame carried a target of 0 and no budget: the amplifier
// braked the rolling wheel at its full current limit for one period, and with the aware plan
// (two healthy wheels braking hard had shifted load off the unpowered one) that wheel slipped:
// over-current on wheel 3 at (−0.6, 0.3, −1.8), 11 ms of slip at −18 N on a 69 N load.
#include "fault_rig.hpp"
#include "kiwi_controller/core/limits.hpp"

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

using namespace kiwi_faults;
using kiwi_controller::master::DriveMode;

namespace {

using Faults = std::vector<std::pair<double, std::string>>;  // (s after the start, fault command)

// test/bags/make_bags.py servo_fault(): cruising at (0.5, 0, 0.2) from t = 0, the teleop
// publishing throughout, a stop command from 21 s, the end at 23 s.
const Faults kServoFaultBag = {
    {3.0, "encoder wheel=2 duration=1.5"},      {7.0, "silence wheel=1 duration=1.5"},
    {11.0, "restart wheel=3 off=1.2"},          {15.0, "overcurrent wheel=1 duration=0.05"},
    {17.5, "drop probability=0.05 duration=3"}, {17.5, "duplicate probability=0.3 duration=3"},
    {17.5, "garbage rate=500 duration=3"}};

struct RunResult {
  long slip_steps[3] = {0, 0, 0};  ///< physics steps (1 kHz) each wheel slipped
  long fault_stop_cycles = 0;
  double path_m = 0.0;             ///< odometry's path length
  /// The first step a wheel was Operation enabled again after a fault: its rim speed then
  /// (ground truth) and whether its amplifier held the node's budget. −1: never re-enabled.
  int reenabled_wheel = -1;
  double reenabled_rim_speed_mps = 0.0;
  bool reenabled_with_budget = false;
};

// Drives `cruise` and publishes it at 50 Hz until `stop_s` (then 0 until `end_s`), injecting
// each fault `phase_ms` after its time.
RunResult run(bool aware, const Twist& cruise, const Faults& faults, double stop_s, double end_s, int phase_ms = 0) {
  master::DriveControllerConfig drive = FaultRig::driveConfig();
  drive.fault_aware_braking = aware;
  FaultRig rig(drive);
  RunResult r;
  EXPECT_GT(rig.runUntil([&] { return rig.master_.allOperational(); }, 2.0), 0.0);
  const double t0 = rig.now();
  rig.command(cruise);
  std::size_t next = 0;
  bool stopped = false, faulted[3] = {false, false, false};
  while (rig.now() < t0 + end_s) {
    const double t = rig.now() - t0;
    while (next < faults.size() && t >= faults[next].first + 1e-3 * phase_ms - 1e-9)
      rig.robot_->injectFault(fault(faults[next++].second));
    if (!stopped && t >= stop_s - 1e-9) {
      rig.command(Twist::Zero());
      stopped = true;
    }
    const bool cycle = rig.stack_->cycleDue();
    rig.step();
    const sim::ContactReport& c = rig.robot_->plant().contacts();
    for (int i = 0; i < 3; ++i) {
      r.slip_steps[i] += c.slipping[i];
      const bool enabled = rig.robot_->amplifier(i).drive_state == KIWI_CO402_OPERATION_ENABLED;
      if (!enabled) faulted[i] = true;
      if (enabled && faulted[i] && r.reenabled_wheel < 0) {
        r.reenabled_wheel = i;
        const Twist body = rig.robot_->plant().state().twist;
        r.reenabled_rim_speed_mps = std::abs(rig.model_.inverse_jacobian.row(i).dot(body));
        r.reenabled_with_budget = rig.robot_->amplifier(i).torque_budget_held;
      }
    }
    if (cycle && rig.mode() == DriveMode::kFaultStop) ++r.fault_stop_cycles;
  }
  r.path_m = rig.controller_.odometry().distance_m;
  return r;
}

long totalSlip(const RunResult& r) { return r.slip_steps[0] + r.slip_steps[1] + r.slip_steps[2]; }

}  // namespace

// The case that slipped: over-current on wheel 3 for 50 ms at (−0.6, 0.3, −1.8), the teleop
// still publishing; the master resets the drive and enables it 0.26 s into the stop.
TEST(FaultAwareBraking, ADriveEnabledMidStopFollowsThePlanWithItsBudget) {
  const RunResult r = run(true, Twist(-0.6, 0.3, -1.8), {{2.0, "overcurrent wheel=3 duration=0.05"}}, 5.0, 7.0);
  std::printf("over-current wheel 3 at (-0.6, 0.3, -1.8): re-enabled at %.3f m/s rim speed, budget %d; slip %ld %ld %ld ms\n",
              r.reenabled_rim_speed_mps, r.reenabled_with_budget, r.slip_steps[0], r.slip_steps[1], r.slip_steps[2]);
  ASSERT_EQ(r.reenabled_wheel, 2);
  EXPECT_GT(r.reenabled_rim_speed_mps, 0.3);  // measured 0.44: the wheel still rolls when enabled
  EXPECT_TRUE(r.reenabled_with_budget);        // from its first tick in Operation enabled
  EXPECT_GT(r.fault_stop_cycles, 10);
  EXPECT_EQ(r.slip_steps[0], 0);
  EXPECT_EQ(r.slip_steps[1], 0);
  EXPECT_EQ(r.slip_steps[2], 0);  // was 11 ms before the enabling frame carried the plan
}

// A recovery at any point of a stop while turning fast: each over-current reset (the reset's
// timing moves with the fault's duration) and a short amplifier restart on each wheel at the
// four twists of kiwi_fault_stops_turning_test, the teleop publishing throughout: no wheel
// slips, the recovering one included, with the aware plan and with the old one.
TEST(FaultAwareBraking, RecoveriesMidStopWhileTurningFastSlipNoWheel) {
  const RobotModel model = kiwi_test::ethonModel();
  const Twist twists[] = {Twist(-0.6, 0.3, -1.8), Twist(0.4, 0.4, 1.8), fastestHoldable(model, Twist(1.0, 0.0, 2.0)),
                          fastestHoldable(model, Twist(-0.3, 1.0, -3.0))};
  int cases = 0, reenabled_moving = 0;
  for (const Twist& twist : twists) {
    for (int wheel = 1; wheel <= 3; ++wheel) {
      std::vector<std::string> texts;
      for (double d : {0.01, 0.05, 0.15, 0.25}) texts.push_back("overcurrent wheel=" + std::to_string(wheel) +
                                                                 " duration=" + std::to_string(d));
      texts.push_back("restart wheel=" + std::to_string(wheel) + " off=0.05");
      for (const std::string& text : texts) {
        for (bool aware : {true, false}) {
          const RunResult r = run(aware, twist, {{2.0, text}}, 5.0, 7.0);
          ++cases;
          reenabled_moving += r.reenabled_wheel == wheel - 1 && r.reenabled_rim_speed_mps > 0.05;
          EXPECT_EQ(totalSlip(r), 0) << text << " at (" << twist.transpose() << ") aware " << aware << ": slip "
                                     << r.slip_steps[0] << " " << r.slip_steps[1] << " " << r.slip_steps[2] << " ms";
          EXPECT_EQ(r.reenabled_wheel, wheel - 1) << text;
          EXPECT_TRUE(r.reenabled_with_budget) << text;
        }
      }
    }
  }
  std::printf("%d recoveries while turning fast, %d of them with the wheel rolling > 0.05 m/s when enabled: 0 slip\n",
              cases, reenabled_moving);
  EXPECT_EQ(cases, 120);
  EXPECT_GE(reenabled_moving, 60);  // most recover mid-stop, not at rest
}

// The servo-fault bag's scenario (encoder fault, heartbeat loss, amplifier restart,
// over-current, a lossy noisy bus) with fault-aware braking, each injection at every
// millisecond phase within the control period: no wheel slips, the robot drives on after
// each recovery.
TEST(FaultAwareBraking, TheServoFaultBagInLockstepSlipsNoWheelAtAnyPhase) {
  for (int phase = 0; phase < 10; ++phase) {
    const RunResult r = run(true, Twist(0.5, 0.0, 0.2), kServoFaultBag, 21.0, 23.0, phase);
    std::printf("servo-fault bag, injections +%d ms: slip %ld %ld %ld ms, %ld fault-stop cycles, path %.3f m\n", phase,
                r.slip_steps[0], r.slip_steps[1], r.slip_steps[2], r.fault_stop_cycles, r.path_m);
    EXPECT_EQ(totalSlip(r), 0) << "phase " << phase;
    EXPECT_GE(r.fault_stop_cycles, 400) << "phase " << phase;  // measured 476..478: four fault stops
    EXPECT_GT(r.path_m, 7.5) << "phase " << phase;             // measured 7.87..7.88 m: it drove on each time
  }
}

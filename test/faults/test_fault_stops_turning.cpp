// Fault stops while turning fast: each per-wheel fault on each wheel at twists up to the
// limits (spinning at 1.8 rad/s while translating, and the fastest turns the robot can hold).
// No healthy wheel slips from the fault to rest, and the robot stops within the braking
// distance along its ray + 3 cm. Lockstep on simulated time (fault_rig.hpp).
#include "fault_rig.hpp"
#include "kiwi_controller/core/limits.hpp"

#include <cstdio>
#include <tuple>

using namespace kiwi_faults;
using kiwi_controller::master::DriveMode;

namespace {

constexpr double kStopMargin_m = 0.03;

struct StopResult {
  long healthy_slip_steps = 0;
  long faulted_slip_steps = 0;  ///< the faulted wheel's own (printed: its amplifier ramps on its own)
  double distance_m = 0.0, braking_m = 0.0, v0 = 0.0;
  /// What the robot travelled while the faulted wheel's bridge was open (over-current,
  /// restart): nothing brakes the motion that turns only that wheel (as in
  /// test_fault_reactions.cpp), so it adds to the bound.
  double unpowered_m = 0.0;
  bool rested = false;
};

StopResult faultStop(bool force_limits, const Twist& twist, const std::string& fault_text, int faulted_wheel) {
  master::DriveControllerConfig drive = FaultRig::driveConfig();
  drive.force_limits = force_limits;
  drive.fault_aware_braking = force_limits;  // the old behaviour has neither
  FaultRig rig(drive);
  StopResult r;
  rig.startDriving(twist, 2.0);
  r.v0 = rig.speed();
  r.braking_m = rig.brakingDistanceAlongRay(rig.robot_->plant().state().twist);
  const Eigen::Vector2d from = rig.position();
  rig.command(twist, false);  // the teleop stops with the fault: driving must not resume
  rig.robot_->injectFault(fault(fault_text));
  const double end = rig.now() + 6.0;
  while (rig.now() < end) {
    rig.step();
    if (!rig.robot_->motor(faulted_wheel).bridge_enabled) r.unpowered_m += rig.speed() * rig.robot_->stepS();
    const sim::ContactReport& c = rig.robot_->plant().contacts();
    for (int i = 0; i < 3; ++i)
      if (c.slipping[i]) ++(i == faulted_wheel ? r.faulted_slip_steps : r.healthy_slip_steps);
    if (rig.atRest() && rig.mode() != DriveMode::kDriving) {
      r.rested = true;
      break;
    }
  }
  r.distance_m = (rig.position() - from).norm();
  return r;
}

using Case = std::tuple<const char*, int, int>;  // fault kind, wheel (1-based), twist index

class FaultStopWhileTurning : public ::testing::TestWithParam<Case> {};

Twist caseTwist(const RobotModel& model, int index) {
  switch (index) {
    case 0: return Twist(-0.6, 0.3, -1.8);  // the encoder-fault repro
    case 1: return Twist(0.4, 0.4, 1.8);
    case 2: return fastestHoldable(model, Twist(1.0, 0.0, 2.0));
    default: return fastestHoldable(model, Twist(-0.3, 1.0, -3.0));
  }
}

}  // namespace

TEST_P(FaultStopWhileTurning, NoHealthyWheelSlipsAndTheStopIsWithinTheBrakingDistance) {
  const char* kind = std::get<0>(GetParam());
  const int wheel = std::get<1>(GetParam());
  const RobotModel model = kiwi_test::ethonModel();
  const Twist twist = caseTwist(model, std::get<2>(GetParam()));
  char text[96];
  if (std::string(kind) == "restart")
    std::snprintf(text, sizeof text, "restart wheel=%d off=0.3", wheel);
  else
    std::snprintf(text, sizeof text, "%s wheel=%d duration=0.8", kind, wheel);
  const StopResult on = faultStop(true, twist, text, wheel - 1);
  const StopResult off = faultStop(false, twist, text, wheel - 1);
  std::printf("%s at (%.2f, %.2f, %.2f): stop %.3f m of %.3f m braking + %.3f m unpowered + 0.03, healthy-wheel slip %ld ms "
              "(old behaviour: %ld ms, %.3f m); faulted wheel slip %ld ms\n",
              text, twist.x(), twist.y(), twist.z(), on.distance_m, on.braking_m, on.unpowered_m, on.healthy_slip_steps,
              off.healthy_slip_steps, off.distance_m, on.faulted_slip_steps);
  EXPECT_TRUE(on.rested);
  EXPECT_EQ(on.healthy_slip_steps, 0);
  EXPECT_LE(on.distance_m, on.braking_m + on.unpowered_m + kStopMargin_m);
}

INSTANTIATE_TEST_SUITE_P(
    EveryWheelEveryKind, FaultStopWhileTurning,
    ::testing::Combine(::testing::Values("encoder", "silence", "overcurrent", "restart"), ::testing::Values(1, 2, 3),
                       ::testing::Values(0, 1, 2, 3)));

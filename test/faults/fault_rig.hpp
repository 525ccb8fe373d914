// The simulated Ethon on sim::LockstepStack (firmware amplifiers, motors, rigid body with
// slip; the node's ROS-free master + DriveController in lockstep on the simulator's clock):
// one physics step per millisecond, one control cycle every 10 ms (100 Hz, the node's
// default). The master's endpoint is wrapped in a FaultInjectingTransport (bus-off, send
// errors); the simulator injects the rest.
#pragma once

#include "kiwi_controller/testing/fault_injecting_transport.h"
#include "kiwi_controller/core/design_metrics.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/master/drive_controller.hpp"
#include "kiwi_controller/sim/lockstep_stack.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"
#include "support/ethon_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <string>

namespace kiwi_faults {

using namespace kiwi_controller;

using kiwi_test::ethonModel;

inline sim::SimParams simParams() {
  FlatConfig flat;
  EXPECT_EQ(loadYamlFlatConfig(std::string(KIWI_SOURCE_DIR) + "/config/sim.yaml", flat), "");
  const sim::SimParamsResult p = sim::parseSimParams(flat);
  EXPECT_TRUE(p.ok()) << p.error;
  return p.params;
}

class FaultRig {
 public:
  static constexpr double kControlRateHz = 100.0;
  static constexpr double kPeriod_s = 1.0 / kControlRateHz;

  explicit FaultRig(const master::DriveControllerConfig& drive = driveConfig())
      : stack_(makeStack(drive)),
        model_(stack_->model()),
        master_(stack_->master()),
        controller_(stack_->controller()),
        slot_(stack_->slot()),
        robot_(&stack_->robot()) {
    stack_->on_cycle = [this] { onCycle(); };
  }

  static master::MasterConfig masterConfig(const RobotModel& model) {
    return sim::LockstepStack::masterConfig(model, simParams(), kControlRateHz);
  }
  static master::DriveControllerConfig driveConfig() {
    master::DriveControllerConfig c;
    c.control_rate_hz = kControlRateHz;
    return c;
  }

  double now() const { return robot_->timeS(); }

  /// Sets the command the rig publishes at 50 Hz (as a teleop would); `publishing` false
  /// stops publishing (the slot keeps the last command, which then ages out).
  void command(const Twist& twist, bool publishing = true) {
    cmd_ = twist;
    publishing_ = publishing;
    next_cmd_s_ = now();
  }

  /// One millisecond of physics; every tenth step a control cycle first.
  void step() {
    if (stack_->cycleDue() && publishing_ && now() >= next_cmd_s_ - 1e-9) {
      slot_.write(cmd_, now());
      next_cmd_s_ += 0.02;
    }
    stack_->step();
  }

  /// Steps until `done` is true (checked after each control cycle) or `timeout_s` passed;
  /// returns the simulated time at which it became true, or −1.
  double runUntil(const std::function<bool()>& done, double timeout_s) {
    const double end = now() + timeout_s;
    while (now() < end) {
      const bool cycle = stack_->cycleDue();
      step();
      if (cycle && done()) return controller_.result().time_s;
    }
    return -1.0;
  }
  void run(double seconds) { runUntil([] { return false; }, seconds); }

  master::DriveMode mode() const { return controller_.result().mode; }
  double speed() const { return robot_->plant().state().twist.head<2>().norm(); }
  double angularSpeed() const { return std::abs(robot_->plant().state().twist.z()); }
  Eigen::Vector2d position() const { return robot_->plant().state().pose.head<2>(); }
  bool atRest() const { return speed() < 1e-3 && angularSpeed() < 1e-3; }

  /// Brings the drives up and drives `twist` for `seconds`.
  void startDriving(const Twist& twist, double seconds) {
    ASSERT_GT(runUntil([this] { return master_.allOperational(); }, 2.0), 0.0) << "drives never became operational";
    command(twist);
    ASSERT_GT(runUntil([this] { return mode() == master::DriveMode::kDriving; }, 0.1), 0.0);
    run(seconds);
  }

  /// The core's braking distance from `speed_mps` (eq. 56: v0² / (2 a_min)), a_min the
  /// shortest vector of the ξ = 0 acceleration section at rest.
  double brakingDistance(double speed_mps) const { return designReport(model_, speed_mps).braking_distance_m; }
  /// The braking distance of a stop from `twist` as bag_replay_test.py computes it: eq. (56)
  /// when not turning; while turning the stop decelerates v and ω together along −(v, ω),
  /// whose linear part is smaller, so v0²/(2 a_ray) with a_ray the smaller linear
  /// deceleration of that ray at the twist and at rest (the limiter's answer to a request
  /// far outside φ_a, as `kiwi_design reserves`).
  double brakingDistanceAlongRay(const Twist& twist) const {
    const double v0 = twist.head<2>().norm();
    double a = extremeAccelerations(model_).min_mps2;
    if (std::abs(twist.z()) > 1e-3) {
      LimiterWorkspace workspace(model_);
      for (const Twist& from : {twist, Twist(Twist::Zero())}) {
        LimiterInput input;
        input.measured_twist = from;
        input.dt_s = kPeriod_s;
        input.requested_twist = from - 100.0 * twist * input.dt_s;
        LimiterOutput out;
        limiterStep(model_, input, workspace, out);
        a = std::min(a, out.limited_accel.head<2>().norm());
      }
    }
    return v0 * v0 / (2.0 * a);
  }

  /// Largest |rim reference| sent so far and how many cycles were in each mode.
  double max_reference_mps = 0.0;
  int cycles_driving = 0, cycles_total = 0;

  std::unique_ptr<can::FaultInjectingTransport> faulty_owner_;
  std::unique_ptr<sim::LockstepStack> stack_;
  const RobotModel& model_;
  master::CanMaster& master_;
  master::DriveController& controller_;
  master::CommandSlot& slot_;
  sim::SimulatedRobot* robot_;
  can::FaultInjectingTransport& faulty_ = *faulty_owner_;
  Twist cmd_ = Twist::Zero();
  bool publishing_ = false;
  double next_cmd_s_ = 0.0;

 private:
  std::unique_ptr<sim::LockstepStack> makeStack(const master::DriveControllerConfig& drive) {
    std::string error;
    auto stack = sim::LockstepStack::create(ethonModel(), simParams(), drive, &error,
                                            [this](can::Transport& bus_end) -> can::Transport& {
                                              faulty_owner_ = std::make_unique<can::FaultInjectingTransport>(bus_end);
                                              return *faulty_owner_;
                                            });
    if (!stack) ADD_FAILURE() << error;
    return stack;
  }
  void onCycle() {
    ++cycles_total;
    if (mode() == master::DriveMode::kDriving) ++cycles_driving;
    for (int i = 0; i < master_.wheelCount(); ++i)
      max_reference_mps = std::max(max_reference_mps, std::abs(master_.wheel(i).reference_rim_speed_mps));
  }
};

inline sim::FaultCommand fault(const std::string& text) {
  sim::FaultCommand c;
  const std::string error = sim::parseFaultCommand(text, c);
  EXPECT_EQ(error, "") << text;
  return c;
}

/// The fastest holdable twist along `direction`: λ and the turning reserve, 2 % inside.
inline Twist fastestHoldable(const RobotModel& model, const Twist& direction) {
  HalfSpaceSet velocity;
  buildVelocitySpace(model, velocity);
  const double lambda = castRay(velocity, direction).scale;
  const double turn = turningReserve(model, direction, model.params.usableFriction());
  return 0.98 * std::min(lambda, turn) * direction;
}

}  // namespace kiwi_faults

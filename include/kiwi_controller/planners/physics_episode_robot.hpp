// The benchmark's robot on the simulator's physics: sim::LockstepStack (firmware amplifiers,
// DC motors, a rigid body with load transfer whose wheels really slip) driven by the node's
// master + DriveController. The planner sees the controller's wheel odometry; its commands
// pass the controller's limiter and force budget as on the robot. Slip time is the time any
// wheel of the plant slips.
#pragma once

#include "kiwi_controller/master/drive_controller.hpp"
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/sim/lockstep_stack.hpp"
#include "kiwi_controller/sim/sim_params.hpp"

#include <memory>
#include <string>

namespace kiwi_controller {
namespace planners {

class PhysicsEpisodeRobot : public EpisodeRobot {
 public:
  PhysicsEpisodeRobot(const RobotModel& model, const sim::SimParams& sim, const master::DriveControllerConfig& drive)
      : model_(model), sim_(sim), drive_(drive) {}
  /// A fresh stack with the plant at `start`, stepped until every drive is operational.
  bool reset(const Pose2& start, std::string& error) override;
  void observe(Pose2& pose, Twist& body_twist) const override;
  Pose2 truePose() const override;
  void drive(const Twist& command, double dt_s, double& slip_time_s) override;
  const char* name() const override { return "physics"; }
  bool tippedOver() const { return stack_ && stack_->robot().plant().tippedOver(); }

 private:
  const RobotModel& model_;
  sim::SimParams sim_;
  master::DriveControllerConfig drive_;
  std::unique_ptr<sim::LockstepStack> stack_;
  Pose2 start_ = Pose2::Zero();
};

}  // namespace planners
}  // namespace kiwi_controller

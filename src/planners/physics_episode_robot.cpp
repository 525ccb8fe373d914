#include "kiwi_controller/planners/physics_episode_robot.hpp"

#include <cmath>

namespace kiwi_controller {
namespace planners {

bool PhysicsEpisodeRobot::reset(const Pose2& start, std::string& error) {
  stack_ = sim::LockstepStack::create(model_, sim_, drive_, &error);
  if (!stack_) return false;
  start_ = start;
  sim::PlantState state = stack_->robot().plant().state();
  state.pose = start;
  stack_->robot().plant().setState(state);
  const double give_up_s = stack_->now() + 2.0;
  while (!stack_->master().allOperational()) {
    if (stack_->now() > give_up_s) {
      error = "the simulated drives did not become operational within 2 s";
      return false;
    }
    stack_->step();
  }
  return true;
}

void PhysicsEpisodeRobot::observe(Pose2& pose, Twist& body_twist) const {
  // Odometry starts at zero where the robot was put: map pose = start ∘ odometry.
  const master::Odometry& o = stack_->controller().odometry();
  const double c = std::cos(start_.z()), s = std::sin(start_.z());
  pose = Pose2(start_.x() + c * o.x_m - s * o.y_m, start_.y() + s * o.x_m + c * o.y_m, start_.z() + o.yaw_rad);
  body_twist = o.twist;
}

Pose2 PhysicsEpisodeRobot::truePose() const { return stack_->robot().plant().state().pose; }

void PhysicsEpisodeRobot::drive(const Twist& command, double dt_s, double& slip_time_s) {
  stack_->slot().write(command, stack_->now());
  const double end_s = stack_->now() + dt_s - 0.5 * stack_->robot().stepS();
  while (stack_->now() < end_s) {
    stack_->step();
    const auto& slipping = stack_->robot().plant().contacts().slipping;
    if (slipping[0] || slipping[1] || slipping[2]) slip_time_s += stack_->robot().stepS();
  }
}

}  // namespace planners
}  // namespace kiwi_controller

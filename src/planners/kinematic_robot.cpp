#include "kiwi_controller/planners/kinematic_robot.hpp"

#include "kiwi_controller/planners/dwa_planner.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace planners {

PlannerStep dwaPlannerStep(DwaPlanner& dwa) {
  return [&dwa](const PlannerStepInput& in, PlannerStepOutput& out) {
    DwaResult r;
    dwa.plan(DwaInput{in.pose, in.goal.head<2>(), in.limits, in.obstacles_base}, r);
    out.command = r.command;
    out.goal_reached = r.goal_reached;
  };
}

EpisodeResult runEpisode(const RobotModel& model, const LimitsProvider& limits_provider,
                         const world::World& world, world::LaserSimulator& laser,
                         const EpisodeConfig& config, const Pose2& start,
                         const std::vector<Pose2>& goals, const PlannerStep& planner,
                         double goal_tolerance_m) {
  EpisodeResult result;
  result.goals_total = static_cast<int>(goals.size());
  const double dt = config.control_period_s;
  HalfSpaceSet true_velocity_space;
  buildVelocitySpace(model, true_velocity_space);

  Pose2 pose = start;
  Twist twist = Twist::Zero();
  PlannerLimits limits;
  std::vector<float> ranges;
  std::vector<Eigen::Vector2d> points;
  WheelVector rim(model.wheel_count);
  double t = 0.0;
  bool in_collision = false;

  for (std::size_t g = 0; g < goals.size(); ++g) {
    const double goal_start = t;
    bool reached = false;
    bool first = true;
    while (t - goal_start < config.goal_timeout_s) {
      laser.scan(world, pose, ranges);
      world::scanToPoints(laser.params(), ranges, points);
      limits_provider.update(twist, limits);

      PlannerStepInput in;
      in.time_s = t;
      in.pose = pose;
      in.twist = twist;
      in.limits = &limits;
      in.obstacles_base = &points;
      in.obstacles_stamp_s = t;
      in.goal = goals[g];
      in.new_goal = first;
      first = false;
      PlannerStepOutput out;
      planner(in, out);
      if (out.goal_reached &&
          (pose.head<2>() - goals[g].head<2>()).norm() <= goal_tolerance_m + 1e-9) {
        reached = true;
        break;
      }

      const Twist cmd = out.command;
      if (rateSlips(model, twist, cmd, dt, config.true_friction)) result.slip_time_s += dt;
      if (rateSlips(model, twist, cmd, dt, config.safe_friction)) result.unsafe_time_s += dt;
      if (!true_velocity_space.contains(cmd, 1e-6)) result.outside_velocity_time_s += dt;
      inverseKinematics(model, cmd, rim);
      result.peak_rim_speed_mps = std::max(result.peak_rim_speed_mps, rim.cwiseAbs().maxCoeff());

      const Pose2 next = integrateTwist(pose, cmd, dt);
      result.distance_m += (next.head<2>() - pose.head<2>()).norm();
      pose = next;
      twist = cmd;
      t += dt;
      const double clearance = world.clearance(pose.head<2>()) - config.robot_radius_m;
      result.min_clearance_m = std::min(result.min_clearance_m, clearance);
      const bool colliding = clearance < 0.0;
      if (colliding && !in_collision) {
        if (result.collisions == 0) {
          result.first_collision_pose = pose;
          result.first_collision_twist = cmd;
        }
        ++result.collisions;
      }
      in_collision = colliding;
    }
    if (!reached) {
      result.failure = "goal " + std::to_string(g) + " not reached within " +
                       std::to_string(config.goal_timeout_s) + " s";
      break;
    }
    ++result.goals_reached;
    result.goal_times_s.push_back(t - goal_start);
  }
  result.time_s = t;
  return result;
}

}  // namespace planners
}  // namespace kiwi_controller

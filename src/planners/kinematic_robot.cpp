#include "kiwi_controller/planners/kinematic_robot.hpp"

#include "kiwi_controller/planners/dwa_planner.hpp"
#include "kiwi_controller/planners/navigation_session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

namespace kiwi_controller {
namespace planners {

PlannerStep dwaPlannerStep(DwaPlanner& dwa) {
  return [&dwa](const PlannerStepInput& in, PlannerStepOutput& out) {
    DwaResult r;
    DwaInput input{in.pose, in.goal.head<2>(), in.limits, in.obstacles_base};
    input.final_goal = in.final_goal;
    input.stop_distance_m = in.stop_distance_m;
    input.facing = in.blind_sector;
    dwa.plan(input, r);
    out.command = r.command;
    out.goal_reached = r.goal_reached;
    out.path = r.best_path;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s, %d/%d samples admissible, cmd (%.2f, %.2f, %.2f)",
                  r.found ? "moving" : (r.window_empty ? "window empty" : "braking"), r.samples_admissible,
                  r.samples_inside, r.command.x(), r.command.y(), r.command.z());
    out.detail = buf;
  };
}

bool KinematicEpisodeRobot::reset(const Pose2& start, std::string& /*error*/) {
  pose_ = start;
  twist_ = Twist::Zero();
  return true;
}

void KinematicEpisodeRobot::observe(Pose2& pose, Twist& body_twist) const {
  pose = pose_;
  body_twist = twist_;
}

void KinematicEpisodeRobot::drive(const Twist& command, double dt_s, double& slip_time_s) {
  if (rateSlips(model_, twist_, command, dt_s, mu_)) slip_time_s += dt_s;
  pose_ = integrateTwist(pose_, command, dt_s);
  twist_ = command;
}

EpisodeResult runEpisode(const RobotModel& model, const LimitsProvider& limits_provider,
                         const world::World& world, world::LaserSimulator& laser,
                         const EpisodeConfig& config, const Pose2& start,
                         const std::vector<Pose2>& goals, const PlannerStep& planner,
                         double goal_tolerance_m) {
  KinematicEpisodeRobot robot(model, config.true_friction);
  return runEpisode(model, limits_provider, world, laser, config, robot, start, goals, planner, goal_tolerance_m);
}

EpisodeResult runEpisode(const RobotModel& model, const LimitsProvider& limits_provider,
                         const world::World& world, world::LaserSimulator& laser,
                         const EpisodeConfig& config, EpisodeRobot& robot, const Pose2& start,
                         const std::vector<Pose2>& goals, const PlannerStep& planner,
                         double goal_tolerance_m) {
  EpisodeResult result;
  result.goals_total = static_cast<int>(goals.size());
  const double dt = config.control_period_s;
  HalfSpaceSet true_velocity_space;
  buildVelocitySpace(model, true_velocity_space);
  if (!robot.reset(start, result.failure)) return result;

  Pose2 pose = start;
  Twist twist = Twist::Zero();
  PlannerLimits limits;
  std::vector<float> ranges;
  std::vector<Eigen::Vector2d> points;
  WheelVector rim(model.wheel_count);
  double t = 0.0;
  bool in_collision = false;

  NavigationSession* nav = config.navigation;
  const double span = std::abs(laser.params().angle_max_rad - laser.params().angle_min_rad) +
                      std::abs(laser.params().angleIncrement());
  const bool blind_sector = span < 2.0 * M_PI - 1e-6;
  for (std::size_t g = 0; g < goals.size(); ++g) {
    const double goal_start = t;
    bool reached = false;
    bool first = true;
    std::vector<Pose2> leg{robot.truePose()};
    while (t - goal_start < config.goal_timeout_s) {
      robot.observe(pose, twist);
      laser.scan(world, robot.truePose(), ranges);
      limits_provider.update(twist, limits);

      PlannerStepInput in;
      in.time_s = t;
      in.pose = pose;
      in.twist = twist;
      in.limits = &limits;
      in.obstacles_stamp_s = t;
      in.goal = goals[g];
      in.target = goals[g];
      in.new_goal = first;
      in.blind_sector = blind_sector;
      if (nav) {
        nav->addScan(t, pose, laser.params(), ranges);
        if (first && !nav->startGoal(t, pose, goals[g], result.failure)) break;
        NavigationStep step;
        nav->update(t, pose, step);
        if (step.failed) {
          result.failure = step.reason;
          break;
        }
        in.goal = step.local_goal;
        in.final_goal = step.final;
        in.stop_distance_m = step.remaining_m;
        in.obstacles_base = step.obstacles_base;
        in.path = &nav->pathOdom();
        in.path_changed = first || step.replanned;
        result.replans += step.replanned ? 1 : 0;
      } else {
        world::scanToPoints(laser.params(), ranges, points);
        in.obstacles_base = &points;
      }
      first = false;
      PlannerStepOutput out;
      planner(in, out);
      // Reached by the planner's own pose (odometry on the physics robot); the true pose's
      // error there is reported apart.
      if (out.goal_reached && in.final_goal &&
          (pose.head<2>() - goals[g].head<2>()).norm() <= goal_tolerance_m + 1e-9) {
        result.max_goal_pose_error_m =
            std::max(result.max_goal_pose_error_m, (robot.truePose().head<2>() - pose.head<2>()).norm());
        reached = true;
        break;
      }

      const Twist cmd = out.command;
      if (rateSlips(model, twist, cmd, dt, config.safe_friction)) result.unsafe_time_s += dt;
      if (!true_velocity_space.contains(cmd, 1e-6)) result.outside_velocity_time_s += dt;
      inverseKinematics(model, cmd, rim);
      result.peak_rim_speed_mps = std::max(result.peak_rim_speed_mps, rim.cwiseAbs().maxCoeff());

      const Pose2 before = robot.truePose();
      robot.drive(cmd, dt, result.slip_time_s);
      const Pose2 after = robot.truePose();
      leg.push_back(after);
      result.distance_m += (after.head<2>() - before.head<2>()).norm();
      t += dt;
      const double clearance = world.clearance(after.head<2>()) - config.robot_radius_m;
      result.min_clearance_m = std::min(result.min_clearance_m, clearance);
      const bool colliding = clearance < 0.0;
      if (colliding && !in_collision) {
        if (result.collisions == 0) {
          result.first_collision_pose = after;
          result.first_collision_twist = cmd;
        }
        ++result.collisions;
      }
      in_collision = colliding;
    }
    if (!reached) {
      if (nav && first) {
        // No path: the goal is skipped (counted apart), the sequence goes on from here.
        ++result.goals_without_path;
        result.failure.clear();
        continue;
      }
      if (result.failure.empty())
        result.failure = "goal " + std::to_string(g) + " not reached within " +
                         std::to_string(config.goal_timeout_s) + " s";
      else
        result.failure = "goal " + std::to_string(g) + ": " + result.failure;
      break;
    }
    ++result.goals_reached;
    result.goal_times_s.push_back(t - goal_start);
    result.goal_paths.push_back(std::move(leg));
  }
  result.time_s = t;
  return result;
}

}  // namespace planners
}  // namespace kiwi_controller

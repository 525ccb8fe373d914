// A kinematic robot in the World and an episode runner shared by the tests and the
// benchmark (ROS-free). The robot follows each command exactly for one control period
// (a perfect velocity controller); the rate that needs, (q_cmd − q)/dt, is checked
// against the slip space of the TRUE friction coefficient — slip time is the time spent
// on commands whose rate lies outside it.
#pragma once

#include "kiwi_controller/planners/planner_limits.hpp"
#include "kiwi_controller/world/world.hpp"

#include <functional>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace planners {

/// What a planner sees each control period and what it answers.
struct PlannerStepInput {
  double time_s = 0.0;
  Pose2 pose = Pose2::Zero();
  Twist twist = Twist::Zero();        ///< measured body twist
  const PlannerLimits* limits = nullptr;
  const std::vector<Eigen::Vector2d>* obstacles_base = nullptr;
  double obstacles_stamp_s = 0.0;
  Pose2 goal = Pose2::Zero();
  bool new_goal = false;              ///< first period of this goal
};

struct PlannerStepOutput {
  Twist command = Twist::Zero();
  bool goal_reached = false;
};

/// A planner under test: one call per control period.
using PlannerStep = std::function<void(const PlannerStepInput&, PlannerStepOutput&)>;

class DwaPlanner;
/// `dwa` as a PlannerStep (it must outlive the step).
PlannerStep dwaPlannerStep(DwaPlanner& dwa);

struct EpisodeConfig {
  double control_period_s = 0.1;
  double goal_timeout_s = 40.0;      ///< per goal
  double robot_radius_m = 0.40;
  double true_friction = 0.26;       ///< μ of the floor (not the planner's safe fraction)
  double safe_friction = 0.26 * 0.58;///< the μ the limits use: time outside is reported too
};

struct EpisodeResult {
  int goals_reached = 0;
  int goals_total = 0;
  double time_s = 0.0;               ///< until the last goal (or timeout)
  double distance_m = 0.0;
  double slip_time_s = 0.0;          ///< commanded rate outside the TRUE-μ slip space
  double unsafe_time_s = 0.0;        ///< commanded rate outside the safe-μ slip space
  double outside_velocity_time_s = 0.0;  ///< command outside the robot's velocity space
  int collisions = 0;                ///< periods that end with the footprint overlapping
  double peak_rim_speed_mps = 0.0;
  double min_clearance_m = 1e9;
  std::vector<double> goal_times_s;
  Pose2 first_collision_pose = Pose2::Zero();  ///< where the first collision began
  Twist first_collision_twist = Twist::Zero();
  std::string failure;               ///< empty when every goal was reached
};

/// Runs the goal sequence from `start`. The laser scans the world every period.
EpisodeResult runEpisode(const RobotModel& model, const LimitsProvider& limits_provider,
                         const world::World& world, world::LaserSimulator& laser,
                         const EpisodeConfig& config, const Pose2& start,
                         const std::vector<Pose2>& goals, const PlannerStep& planner,
                         double goal_tolerance_m);

}  // namespace planners
}  // namespace kiwi_controller

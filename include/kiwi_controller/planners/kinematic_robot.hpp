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
  Pose2 goal = Pose2::Zero();         ///< where to drive now: the goal, or a carrot on the path
  Pose2 target = Pose2::Zero();       ///< the goal itself
  bool new_goal = false;              ///< first period of this goal
  /// With a global path: `goal` is a waypoint unless final_goal, the stop is
  /// stop_distance_m ahead along the path, and `path` holds the path (odom) to the goal.
  bool final_goal = true;
  double stop_distance_m = -1.0;      ///< < 0: the straight distance to `goal`
  const std::vector<Eigen::Vector2d>* path = nullptr;
  bool path_changed = false;          ///< a new path this period (new goal or replan)
  bool blind_sector = false;          ///< the laser does not see all around
};

struct PlannerStepOutput {
  Twist command = Twist::Zero();
  bool goal_reached = false;
  std::string detail;                 ///< one line on what the planner does (the nodes' ~status)
  std::vector<Pose2> path;            ///< its local plan in odom (the nodes' ~path), may be empty
};

/// A planner under test: one call per control period.
using PlannerStep = std::function<void(const PlannerStepInput&, PlannerStepOutput&)>;

class DwaPlanner;
/// `dwa` as a PlannerStep (it must outlive the step).
PlannerStep dwaPlannerStep(DwaPlanner& dwa);

class NavigationSession;

struct EpisodeConfig {
  double control_period_s = 0.1;
  double goal_timeout_s = 40.0;      ///< per goal
  double robot_radius_m = 0.40;
  double true_friction = 0.26;       ///< μ of the floor (not the planner's safe fraction)
  double safe_friction = 0.26 * 0.58;///< the μ the limits use: time outside is reported too
  /// Global path, obstacle memory and replanning around the planner (null: the planner
  /// drives straight at each goal on the latest scan). Episodes run in its odom = map.
  NavigationSession* navigation = nullptr;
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
  /// The true poses of each reached goal's leg, from its start to the stop at the goal
  /// (one per control period): the executed path the time-optimal yardstick is run on.
  std::vector<std::vector<Pose2>> goal_paths;
  Pose2 first_collision_pose = Pose2::Zero();  ///< where the first collision began
  Twist first_collision_twist = Twist::Zero();
  int goals_without_path = 0;        ///< goals the global planner found no path to (skipped)
  int replans = 0;
  /// Largest distance between the planner's pose (odometry) and the true pose at a goal [m].
  double max_goal_pose_error_m = 0.0;
  std::string failure;               ///< empty when every goal was reached
};

/// The robot an episode drives: the kinematic robot below, or the simulator's physics
/// (physics_episode_robot.hpp). Poses are in the world's frame (`map`).
class EpisodeRobot {
 public:
  virtual ~EpisodeRobot() = default;
  /// At rest at `start`; false and a reason when it cannot start.
  virtual bool reset(const Pose2& start, std::string& error) = 0;
  /// What the planner sees: the pose and body twist it would get from odometry.
  virtual void observe(Pose2& pose, Twist& body_twist) const = 0;
  /// Where the robot really is (for the laser and collisions).
  virtual Pose2 truePose() const = 0;
  /// Follows `command` for one control period `dt_s`; adds the time a wheel slipped.
  virtual void drive(const Twist& command, double dt_s, double& slip_time_s) = 0;
  virtual const char* name() const = 0;
};

/// Follows each command exactly (a perfect velocity controller); slip time is the time on
/// commands whose rate (q_cmd − q)/dt lies outside the slip space of `true_friction`.
class KinematicEpisodeRobot : public EpisodeRobot {
 public:
  KinematicEpisodeRobot(const RobotModel& model, double true_friction) : model_(model), mu_(true_friction) {}
  bool reset(const Pose2& start, std::string& error) override;
  void observe(Pose2& pose, Twist& body_twist) const override;
  Pose2 truePose() const override { return pose_; }
  void drive(const Twist& command, double dt_s, double& slip_time_s) override;
  const char* name() const override { return "kinematic"; }

 private:
  const RobotModel& model_;
  double mu_;
  Pose2 pose_ = Pose2::Zero();
  Twist twist_ = Twist::Zero();
};

/// Runs the goal sequence from `start` on `robot`. The laser scans the world from the
/// robot's true pose every period.
EpisodeResult runEpisode(const RobotModel& model, const LimitsProvider& limits_provider,
                         const world::World& world, world::LaserSimulator& laser,
                         const EpisodeConfig& config, EpisodeRobot& robot, const Pose2& start,
                         const std::vector<Pose2>& goals, const PlannerStep& planner,
                         double goal_tolerance_m);

/// The same on the kinematic robot with config.true_friction.
EpisodeResult runEpisode(const RobotModel& model, const LimitsProvider& limits_provider,
                         const world::World& world, world::LaserSimulator& laser,
                         const EpisodeConfig& config, const Pose2& start,
                         const std::vector<Pose2>& goals, const PlannerStep& planner,
                         double goal_tolerance_m);

}  // namespace planners
}  // namespace kiwi_controller

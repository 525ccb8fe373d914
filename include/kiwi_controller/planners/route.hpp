// A goal reached along the global planner's path (ROS-free; used by the planner nodes and
// the benchmark alike). The local planner drives to a carrot on the path (PathFollower);
// obstacles seen on the way (live scan and obstacle memory) that block the path ahead make
// a replan around them. The carrot is kept in sight: the farthest point up to the lookahead
// that a straight line from the robot reaches past the obstacles in view; with none in
// sight (the robot overshot a turn behind a wall) the path is replanned from where it is.
// Without a map the carrot is the goal itself.
//
// Frames: everything here is in `map`; callers convert odom ↔ map.
#pragma once

#include "kiwi_controller/planners/global_planner.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace kiwi_controller {
namespace planners {

struct RouteParams {
  PathFollowerParams follower;
  /// How often the path ahead is checked against the obstacles [s].
  double blocked_check_period_s = 0.5;
  /// Obstacles block the path when it passes closer than this to them [m] (the footprint;
  /// the global planner's robot radius when ≤ 0).
  double blocked_radius_m = 0.0;
  /// Only the path this far ahead of the robot is checked [m] (sensor range).
  double blocked_lookahead_m = 4.0;
  /// After a failed replan, the old path is kept and retried; the goal fails when no path
  /// is found for this long [s].
  double give_up_after_s = 10.0;
  /// The carrot is moved back along the path to the farthest point in sight: the straight
  /// line from the robot to it passes no obstacle in view closer than sight_radius_m. A
  /// carrot behind a wall pulls a local planner that scores the straight distance to it into
  /// the wall (a local minimum). With no point in sight, a replan from the robot (at most
  /// once per blocked_check_period_s).
  bool carrot_in_sight = true;
  /// Half width of that line of sight [m]: wider than half the laser's point spacing on a
  /// near wall (so the line does not slip between points), far below the footprint (a line
  /// as wide as the footprint pulls the carrot back at every corner the path rounds closely,
  /// slowing each turn: the office with the taller robot took up to 29 % longer).
  double sight_radius_m = 0.05;
  double sight_step_m = 0.1;  ///< spacing of the points tried back from the lookahead [m]
};

std::string validate(const RouteParams& params);

struct RouteStep {
  Eigen::Vector2d local_goal{0.0, 0.0};  ///< where the local planner drives now (map)
  bool final = true;                      ///< local_goal is the goal itself
  double remaining_m = 0.0;               ///< path length to the goal (straight line without a path)
  bool replanned = false;                 ///< the path changed this step
  bool failed = false;                    ///< no way to the goal: give up (reason says why)
  std::string reason;
};

class Route {
 public:
  /// `planner` may be null or without a map: the goal is then driven to directly. It must
  /// outlive the route.
  Route(GlobalPlanner* planner, const RouteParams& params);

  /// A new goal from `robot`. False with a one-line reason when the planner has a map and
  /// finds no path (the goal must then be reported failed); `obstacles` (optional) count as
  /// obstacles for this plan.
  bool start(double now_s, const Eigen::Vector2d& robot, const Eigen::Vector2d& goal, std::string& reason,
             const std::vector<Eigen::Vector2d>* obstacles = nullptr);
  /// One period: progress along the path, a replan when `obstacles` block it ahead.
  void update(double now_s, const Eigen::Vector2d& robot, const std::vector<Eigen::Vector2d>& obstacles,
              RouteStep& out);
  void clear();

  bool active() const { return active_; }
  bool hasPath() const { return follower_.hasPath(); }
  const GlobalPath& path() const { return path_; }
  int replans() const { return replans_; }
  const Eigen::Vector2d& goal() const { return goal_; }

 private:
  bool replan(const Eigen::Vector2d& robot, const std::vector<Eigen::Vector2d>* obstacles, std::string& reason);

  GlobalPlanner* planner_;
  RouteParams params_;
  PathFollower follower_;
  GlobalPath path_, candidate_;
  Eigen::Vector2d goal_{0.0, 0.0};
  bool active_ = false;
  double next_check_s_ = 0.0;
  double blocked_since_s_ = -1.0;  ///< < 0: not blocked
  /// Moves `carrot` back to the farthest point in sight; false when none is.
  bool carrotInSight(const Eigen::Vector2d& robot, const std::vector<Eigen::Vector2d>& obstacles, double radius,
                     Carrot& carrot);

  int replans_ = 0;
  double next_sight_replan_s_ = 0.0;
  std::vector<Eigen::Vector2d> near_, sight_near_;
  std::vector<double> sight_required_;
};

}  // namespace planners
}  // namespace kiwi_controller

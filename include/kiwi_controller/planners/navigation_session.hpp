// What the planner nodes and the benchmark both do around a local planner (ROS-free): the
// scans go into the obstacle memory (so a laser's blind sector stays covered; the map's
// obstacles there too, for what the robot has not seen yet), each goal
// gets a route on the map (global path, carrot, replans), and each period the local
// planner gets its inputs — the carrot, the distance left to the stop, the obstacles
// (memory and live scan) in base_link.
//
// Frames: the robot's pose, the goals and the memory are in odom; the map and the global
// path in map; odom's origin in map is given (the world simulator's map → odom).
#pragma once

#include "kiwi_controller/planners/global_planner.hpp"
#include "kiwi_controller/planners/obstacle_memory.hpp"
#include "kiwi_controller/planners/planner_limits.hpp"
#include "kiwi_controller/planners/route.hpp"
#include "kiwi_controller/world/world.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace planners {

/// The clearance the global path keeps: the local planner's footprint plus at most 0.03 m of
/// its margin. More would close the 0.9 m doors of a 0.7 m robot on a 5 cm map (the raster
/// costs up to a cell per side); the local planner keeps its full margin on the exact scan.
inline double globalPathRadius(double footprint_m, double local_margin_m) {
  return footprint_m + std::min(std::max(local_margin_m, 0.0), 0.03);
}

struct NavigationParams {
  GlobalPlannerParams global;
  RouteParams route;
  ObstacleMemoryParams memory;
  bool use_memory = true;          ///< false: the latest scan alone
  double obstacle_range_m = 6.0;   ///< memory points farther from the robot are not passed on [m]
};

std::string validate(const NavigationParams& params);

struct NavigationStep {
  Pose2 local_goal = Pose2::Zero();  ///< odom: the carrot, or the goal itself
  bool final = true;                 ///< local_goal is the goal
  double remaining_m = 0.0;          ///< to the goal along the path [m]
  bool replanned = false;
  bool failed = false;               ///< the goal cannot be reached: reason says why
  std::string reason;
  /// The latest scan, and in the laser's blind sector the memory's points and the map's
  /// obstacle boundary, in base_link at the pose update() was given.
  const std::vector<Eigen::Vector2d>* obstacles_base = nullptr;
};

class NavigationSession {
 public:
  explicit NavigationSession(const NavigationParams& params);

  /// A map to plan on (empty map: drive straight at goals). Error line, or empty.
  std::string setMap(const world::OccupancyGrid& map);
  bool hasMap() const { return planner_.hasMap(); }
  /// odom's origin in map (x, y, yaw).
  void setOdomInMap(const Pose2& odom_in_map) { odom_in_map_ = odom_in_map; }

  /// A scan taken with the robot at `robot_odom` (its pose at `stamp_s`, not the latest:
  /// update() re-expresses the scan at the pose it is given); `laser` gives its beams and mount. Error
  /// line (the memory refused the scan's geometry), or empty.
  std::string addScan(double stamp_s, const Pose2& robot_odom, const world::LaserParams& laser,
               const std::vector<float>& ranges);

  /// A new goal (odom). False with a one-line reason when there is a map and no path.
  bool startGoal(double now_s, const Pose2& robot_odom, const Pose2& goal_odom, std::string& reason);
  /// This period's inputs for the local planner.
  void update(double now_s, const Pose2& robot_odom, NavigationStep& out);
  void clearGoal();

  /// The global path in odom (empty without a map or a goal), for ND's waypoints and ~path.
  const std::vector<Eigen::Vector2d>& pathOdom() const { return path_odom_; }
  const GlobalPath& pathMap() const { return route_.path(); }
  const ObstacleMemory& memory() const { return memory_; }
  int replans() const { return route_.replans(); }
  const Pose2& odomInMap() const { return odom_in_map_; }

  Eigen::Vector2d toMap(const Eigen::Vector2d& p_odom) const;
  Eigen::Vector2d toOdom(const Eigen::Vector2d& p_map) const;

 private:
  void refreshPathOdom();

  NavigationParams params_;
  GlobalPlanner planner_;
  Route route_;
  ObstacleMemory memory_;
  Pose2 odom_in_map_ = Pose2::Zero();
  Pose2 goal_odom_ = Pose2::Zero();
  std::vector<Eigen::Vector2d> scan_base_, memory_base_, obstacles_base_, obstacles_map_, path_odom_;
  world::LaserParams laser_;   ///< of the latest scan
  bool full_circle_ = true;    ///< it covers 360°: the memory adds nothing the scan does not show
  std::vector<Eigen::Vector2d> map_edges_;  ///< the map's obstacle boundary cells (centres, map)
  double scan_stamp_s_ = -1e9;
  Pose2 scan_pose_odom_ = Pose2::Zero();  ///< where the robot was when the latest scan was taken
};

}  // namespace planners
}  // namespace kiwi_controller

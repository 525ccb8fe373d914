// Obstacle memory (ROS-free), as a costmap's obstacle layer keeps it: laser hits remembered in
// odom for persistence_s, one per cell_size_m cell (the newest), and cleared by later beams
// that pass through them — so the blind sector of a 270° laser stays covered while the robot
// turns or drives past. A beam clears a point only inside the laser's own field of view
// (LaserParams' angle_min..angle_max and mount, not an assumed 360°), and only when both beams
// around the point's bearing reach beyond it by clear_range_margin_m (+inf = nothing up to
// range_max); an invalid range (NaN, −inf, below range_min) clears nothing.
//
// Bounded: at most max_points, the oldest dropped first; no allocation once the buffers have
// grown to max_points + one scan.
#pragma once

#include "kiwi_controller/planners/planner_limits.hpp"
#include "kiwi_controller/world/world.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace planners {

struct ObstacleMemoryParams {
  double persistence_s = 10.0;          ///< a point not seen again for this long is forgotten [s]
  double cell_size_m = 0.05;            ///< dedupe: one point per cell of this size (odom grid) [m]
  int max_points = 20000;               ///< bound; the oldest are dropped first
  double clear_range_margin_m = 0.10;   ///< a beam clears points closer than its range minus this [m]
  /// Remembered points closer than this to the robot's centre are dropped on each scan (the
  /// robot stands there, so they are gone); 0 = off [m].
  double footprint_clear_radius_m = 0.0;
};

/// Empty when valid, else one line naming the field.
std::string validate(const ObstacleMemoryParams& params);

class ObstacleMemory {
 public:
  struct Point {
    Eigen::Vector2d odom{0.0, 0.0};  ///< [m]
    double stamp_s = 0.0;            ///< when it was last seen
    std::uint64_t key = 0;           ///< its dedupe cell
  };

  explicit ObstacleMemory(const ObstacleMemoryParams& params = ObstacleMemoryParams());

  /// One scan taken at `stamp_s` with base_link at `robot_pose_odom` (x, y, θ); the laser sits
  /// at laser.mount_xy_m / mount_yaw_rad in base_link and beam i points at angle_min_rad +
  /// i·angleIncrement() in its frame. Expires (as expire(stamp_s)), clears, then inserts the
  /// hits (finite ranges within [range_min, range_max]). A stamp earlier than the last one
  /// (a bag loop, a time reset) forgets everything first. Empty on success, else one line
  /// naming the field (nothing changes then).
  std::string addScan(double stamp_s, const Pose2& robot_pose_odom, const world::LaserParams& laser,
                      const std::vector<float>& ranges);
  /// Forgets the points last seen more than persistence_s before `now_s`.
  void expire(double now_s);
  /// Memory points within `max_distance_m` of the robot, in base_link [m] (cleared first).
  void pointsInBase(const Pose2& robot_pose_odom, double max_distance_m, std::vector<Eigen::Vector2d>& out) const;
  /// Every memory point in odom [m] (cleared first), e.g. for display or the global planner.
  void pointsInOdom(std::vector<Eigen::Vector2d>& out) const;

  const std::vector<Point>& points() const { return points_; }  ///< oldest first
  std::size_t size() const { return points_.size(); }
  void clear();
  const ObstacleMemoryParams& params() const { return params_; }

 private:
  std::uint64_t keyOf(const Eigen::Vector2d& p) const;
  void rebuildIndex();
  void compact();

  ObstacleMemoryParams params_;
  std::vector<Point> points_;
  std::vector<std::uint8_t> dead_;
  std::vector<std::int32_t> table_;   ///< open addressing: key → index in points_, −1 empty
  int table_bits_ = 0;
  double latest_stamp_s_ = -1e300;
};

}  // namespace planners
}  // namespace kiwi_controller

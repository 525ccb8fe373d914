#include "kiwi_controller/planners/navigation_session.hpp"

#include "kiwi_controller/planners/pose_history.hpp"

#include <cmath>
#include <cstdint>

namespace kiwi_controller {
namespace planners {

std::string validate(const NavigationParams& p) {
  std::string e = validate(p.global);
  if (e.empty()) e = validate(p.route);
  if (e.empty()) e = validate(p.memory);
  if (e.empty() && !(p.obstacle_range_m > 0.0)) e = "obstacle_range_m: must be > 0";
  return e;
}

NavigationSession::NavigationSession(const NavigationParams& params)
    : params_(params), planner_(params.global), route_(&planner_, params.route), memory_(params.memory) {}

std::string NavigationSession::setMap(const world::OccupancyGrid& map) {
  const std::string e = planner_.setMap(map);
  route_.clear();
  path_odom_.clear();
  map_edges_.clear();
  if (!e.empty()) return e;
  // The map's obstacle boundary: obstacle cells with a traversable-side (free) 4-neighbour.
  auto obstacle = [&](int cx, int cy) {
    if (!map.inBounds(cx, cy)) return false;
    const std::int8_t v = map.at(cx, cy);
    return v >= params_.global.occupied_threshold || (v < 0 && params_.global.unknown_is_lethal);
  };
  for (int cy = 0; cy < map.height; ++cy)
    for (int cx = 0; cx < map.width; ++cx) {
      if (!obstacle(cx, cy)) continue;
      const bool edge = (map.inBounds(cx - 1, cy) && !obstacle(cx - 1, cy)) ||
                        (map.inBounds(cx + 1, cy) && !obstacle(cx + 1, cy)) ||
                        (map.inBounds(cx, cy - 1) && !obstacle(cx, cy - 1)) ||
                        (map.inBounds(cx, cy + 1) && !obstacle(cx, cy + 1));
      if (edge) map_edges_.push_back(map.cellCenter(cx, cy));
    }
  return e;
}

Eigen::Vector2d NavigationSession::toMap(const Eigen::Vector2d& p) const {
  const double c = std::cos(odom_in_map_.z()), s = std::sin(odom_in_map_.z());
  return odom_in_map_.head<2>() + Eigen::Vector2d(c * p.x() - s * p.y(), s * p.x() + c * p.y());
}

Eigen::Vector2d NavigationSession::toOdom(const Eigen::Vector2d& p) const {
  const double c = std::cos(odom_in_map_.z()), s = std::sin(odom_in_map_.z());
  const Eigen::Vector2d d = p - odom_in_map_.head<2>();
  return Eigen::Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
}

std::string NavigationSession::addScan(double stamp_s, const Pose2& robot_odom, const world::LaserParams& laser,
                                       const std::vector<float>& ranges) {
  scan_stamp_s_ = stamp_s;
  scan_pose_odom_ = robot_odom;
  laser_ = laser;
  const double span = std::abs(laser.angle_max_rad - laser.angle_min_rad) + std::abs(laser.angleIncrement());
  full_circle_ = span >= 2.0 * M_PI - 1e-6;
  world::scanToPoints(laser, ranges, scan_base_);
  if (!params_.use_memory) return {};
  return memory_.addScan(stamp_s, robot_odom, laser, ranges);  // expires too
}

void NavigationSession::refreshPathOdom() {
  path_odom_.clear();
  for (const Eigen::Vector2d& p : route_.path().points) path_odom_.push_back(toOdom(p));
}

bool NavigationSession::startGoal(double now_s, const Pose2& robot_odom, const Pose2& goal_odom,
                                  std::string& reason) {
  goal_odom_ = goal_odom;
  obstacles_map_.clear();
  for (const Eigen::Vector2d& p : obstacles_base_) {
    const double c = std::cos(robot_odom.z()), s = std::sin(robot_odom.z());
    obstacles_map_.push_back(toMap(robot_odom.head<2>() + Eigen::Vector2d(c * p.x() - s * p.y(), s * p.x() + c * p.y())));
  }
  const bool ok = route_.start(now_s, toMap(robot_odom.head<2>()), toMap(goal_odom.head<2>()), reason,
                               obstacles_map_.empty() ? nullptr : &obstacles_map_);
  refreshPathOdom();
  return ok;
}

void NavigationSession::clearGoal() {
  route_.clear();
  path_odom_.clear();
}

void NavigationSession::update(double now_s, const Pose2& robot_odom, NavigationStep& out) {
  out = NavigationStep{};
  // Obstacles in base_link: the latest scan, and from the memory the points outside the
  // laser's field of view (its blind sector). Inside it the scan itself shows what is there;
  // the memory's copies of those points would only multiply the local planner's work.
  // The scan from the pose it was taken at, seen from the pose of now.
  if (robot_odom == scan_pose_odom_) {
    obstacles_base_ = scan_base_;
  } else {
    obstacles_base_.clear();
    for (const Eigen::Vector2d& p : scan_base_) obstacles_base_.push_back(reexpress(p, scan_pose_odom_, robot_odom));
  }
  if (params_.use_memory) {
    memory_.pointsInBase(robot_odom, params_.obstacle_range_m, memory_base_);
    const double c_m = std::cos(laser_.mount_yaw_rad), s_m = std::sin(laser_.mount_yaw_rad);
    const double half_step = 0.5 * std::abs(laser_.angleIncrement());
    for (const Eigen::Vector2d& p : memory_base_) {
      const Eigen::Vector2d d = p - laser_.mount_xy_m;
      const double a = std::atan2(-s_m * d.x() + c_m * d.y(), c_m * d.x() + s_m * d.y());
      if (!full_circle_ && (a < laser_.angle_min_rad - half_step || a > laser_.angle_max_rad + half_step))
        obstacles_base_.push_back(p);
    }
  }
  // The map's obstacles in the blind sector too: what the robot has not seen yet (a goal
  // behind it) but the map knows.
  if (!full_circle_ && !map_edges_.empty()) {
    const double c_r = std::cos(robot_odom.z()), s_r = std::sin(robot_odom.z());
    const double c_m = std::cos(laser_.mount_yaw_rad), s_m = std::sin(laser_.mount_yaw_rad);
    const double half_step = 0.5 * std::abs(laser_.angleIncrement());
    const Eigen::Vector2d robot_map = toMap(robot_odom.head<2>());
    const double range2 = params_.obstacle_range_m * params_.obstacle_range_m;
    for (const Eigen::Vector2d& q : map_edges_) {
      if ((q - robot_map).squaredNorm() > range2) continue;
      const Eigen::Vector2d o = toOdom(q) - robot_odom.head<2>();
      const Eigen::Vector2d p(c_r * o.x() + s_r * o.y(), -s_r * o.x() + c_r * o.y());
      const Eigen::Vector2d d = p - laser_.mount_xy_m;
      const double a = std::atan2(-s_m * d.x() + c_m * d.y(), c_m * d.x() + s_m * d.y());
      if (a < laser_.angle_min_rad - half_step || a > laser_.angle_max_rad + half_step) obstacles_base_.push_back(p);
    }
  }
  out.obstacles_base = &obstacles_base_;

  obstacles_map_.clear();
  const double c = std::cos(robot_odom.z()), s = std::sin(robot_odom.z());
  for (const Eigen::Vector2d& p : obstacles_base_)
    obstacles_map_.push_back(toMap(robot_odom.head<2>() + Eigen::Vector2d(c * p.x() - s * p.y(), s * p.x() + c * p.y())));
  RouteStep step;
  route_.update(now_s, toMap(robot_odom.head<2>()), obstacles_map_, step);
  if (step.replanned) refreshPathOdom();
  out.final = step.final;
  out.remaining_m = step.remaining_m;
  out.replanned = step.replanned;
  out.failed = step.failed;
  out.reason = step.reason;
  out.local_goal = step.final ? goal_odom_ : Pose2(toOdom(step.local_goal).x(), toOdom(step.local_goal).y(), goal_odom_.z());
}

}  // namespace planners
}  // namespace kiwi_controller

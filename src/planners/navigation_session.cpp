#include "kiwi_controller/planners/navigation_session.hpp"

#include <cmath>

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
  // Obstacles in base_link: the memory (which holds the latest scan's hits too) or the scan.
  if (params_.use_memory) memory_.pointsInBase(robot_odom, params_.obstacle_range_m, obstacles_base_);
  else obstacles_base_ = scan_base_;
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

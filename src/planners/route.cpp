#include "kiwi_controller/planners/route.hpp"
#include "kiwi_controller/world/world.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kiwi_controller {
namespace planners {

std::string validate(const RouteParams& p) {
  std::ostringstream out;
  const std::string f = validate(p.follower);
  if (!f.empty()) return f;
  if (!(p.blocked_check_period_s > 0.0)) out << "blocked_check_period_s: must be > 0";
  else if (!std::isfinite(p.blocked_radius_m)) out << "blocked_radius_m: must be finite";
  else if (!(p.blocked_lookahead_m > 0.0)) out << "blocked_lookahead_m: must be > 0";
  else if (!(p.give_up_after_s > 0.0)) out << "give_up_after_s: must be > 0";
  else if (!(p.sight_radius_m > 0.0 && std::isfinite(p.sight_radius_m))) out << "sight_radius_m: must be > 0";
  else if (!(p.sight_step_m > 0.0 && std::isfinite(p.sight_step_m))) out << "sight_step_m: must be > 0";
  return out.str();
}

Route::Route(GlobalPlanner* planner, const RouteParams& params)
    : planner_(planner), params_(params), follower_(params.follower) {}

void Route::clear() {
  active_ = false;
  path_.clear();
  follower_.setPath(path_);
  blocked_since_s_ = -1.0;
}

bool Route::replan(const Eigen::Vector2d& robot, const std::vector<Eigen::Vector2d>* obstacles,
                   std::string& reason) {
  if (!planner_->plan(robot, goal_, candidate_, &reason, obstacles)) return false;
  path_ = candidate_;
  follower_.setPath(path_);
  return true;
}

bool Route::start(double now_s, const Eigen::Vector2d& robot, const Eigen::Vector2d& goal, std::string& reason,
                  const std::vector<Eigen::Vector2d>* obstacles) {
  clear();
  goal_ = goal;
  replans_ = 0;
  next_check_s_ = now_s + params_.blocked_check_period_s;
  next_sight_replan_s_ = now_s;
  if (planner_ && planner_->hasMap()) {
    // A plan that counts the obstacles in view first; without them when they close every
    // way (a person standing in the only door still leaves the map's way).
    std::string with_obstacles;
    if (!(obstacles && replan(robot, obstacles, with_obstacles)) && !replan(robot, nullptr, reason)) return false;
  }
  active_ = true;
  return true;
}

void Route::update(double now_s, const Eigen::Vector2d& robot, const std::vector<Eigen::Vector2d>& obstacles,
                   RouteStep& out) {
  out = RouteStep{};
  out.local_goal = goal_;
  out.remaining_m = (goal_ - robot).norm();
  if (!active_ || !follower_.hasPath()) return;

  Carrot carrot = follower_.update(robot);
  if (now_s >= next_check_s_) {
    next_check_s_ = now_s + params_.blocked_check_period_s;
    // Only obstacles near the path ahead matter (and only those in sensor range).
    near_.clear();
    const double radius = params_.blocked_radius_m > 0.0 ? params_.blocked_radius_m : planner_->params().robot_radius_m;
    for (const Eigen::Vector2d& p : obstacles)
      if ((p - robot).norm() <= params_.blocked_lookahead_m + radius) near_.push_back(p);
    if (GlobalPlanner::blocked(path_, carrot.segment, near_, radius, &carrot.projection)) {
      if (blocked_since_s_ < 0.0) blocked_since_s_ = now_s;
      std::string reason;
      if (replan(robot, &near_, reason)) {
        ++replans_;
        out.replanned = true;
        blocked_since_s_ = -1.0;
        carrot = follower_.update(robot);
      } else if (now_s - blocked_since_s_ >= params_.give_up_after_s) {
        out.failed = true;
        out.reason = "the way to the goal is blocked: " + reason;
        active_ = false;
        return;
      }
    } else {
      blocked_since_s_ = -1.0;
    }
  }
  if (params_.carrot_in_sight) {
    const double radius = params_.sight_radius_m;
    if (!carrotInSight(robot, obstacles, radius, carrot) && now_s >= next_sight_replan_s_) {
      // Nothing of the path ahead in sight: the robot is off it behind an obstacle (past a
      // turn it overshot). A path from here leads round that obstacle.
      next_sight_replan_s_ = now_s + params_.blocked_check_period_s;
      std::string reason;
      if (replan(robot, &sight_near_, reason) || replan(robot, nullptr, reason)) {
        ++replans_;
        out.replanned = true;
        carrot = follower_.update(robot);
        carrotInSight(robot, obstacles, radius, carrot);
      }
    }
  }
  out.local_goal = carrot.is_goal ? goal_ : carrot.point;
  out.final = carrot.is_goal;
  out.remaining_m = carrot.remaining_m + carrot.cross_track_m;
}

bool Route::carrotInSight(const Eigen::Vector2d& robot, const std::vector<Eigen::Vector2d>& obstacles,
                          double radius, Carrot& carrot) {
  const double lookahead = follower_.params().lookahead_m;
  const double total = follower_.length_m();
  const double far_s = std::min(carrot.progress_m + lookahead, total);
  // An obstacle blocks the line when it comes closer to it than the radius — or, when the
  // robot is already nearer than that, closer than the robot is now (so it can leave).
  sight_near_.clear();
  sight_required_.clear();
  for (const Eigen::Vector2d& q : obstacles) {
    const double d = (q - robot).norm();
    if (d > carrot.cross_track_m + lookahead + radius) continue;  // farther than any line's end
    sight_near_.push_back(q);
    sight_required_.push_back(std::min(radius, d - 1e-3));
  }
  auto inSight = [&](const Eigen::Vector2d& p) {
    for (std::size_t i = 0; i < sight_near_.size(); ++i)
      if (world::pointSegmentDistance(sight_near_[i], world::Segment{robot, p}) < sight_required_[i]) return false;
    return true;
  };
  const int steps = static_cast<int>(std::ceil((far_s - carrot.progress_m) / params_.sight_step_m - 1e-9));
  for (int k = 0; k <= steps; ++k) {
    const double s = std::max(carrot.progress_m, far_s - k * params_.sight_step_m);
    const Eigen::Vector2d p = carrot.is_goal && k == 0 ? carrot.point : follower_.pointAtArc(s);
    if (!inSight(p)) continue;
    if (k > 0) {
      carrot.point = p;
      carrot.is_goal = false;
    }
    return true;
  }
  return false;
}

}  // namespace planners
}  // namespace kiwi_controller

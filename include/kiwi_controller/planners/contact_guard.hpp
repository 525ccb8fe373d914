// The last check between a local planner's twist and cmd_vel (ROS-free): towards every
// obstacle point the robot's approach speed stays low enough to stop before its footprint
// (plus a clearance) touches the point, after holding the command for one period:
//   v·n_i ≤ b_i = −a·τ + √((a·τ)² + 2·a·g_i),   g_i = |p_i| − r − clearance (b_i = 0 if g_i ≤ 0)
// (stopping distance v·τ + v²/(2a) ≤ g_i), n_i the unit direction to p_i in base_link, a the
// braking rate the guard counts on, τ the period. The linear velocity becomes the nearest one
// (Euclidean) that keeps every such bound; motion along and away from obstacles is untouched,
// so a robot sliding past a door's jamb goes on. The footprint is a circle about base_link,
// so the rotation is left as it is. The zero velocity always keeps the bounds; projection onto
// a convex set holding zero never lengthens the velocity, so only points whose bound is below
// the commanded speed can bind. Planners predict their paths as if the robot followed them
// exactly; on the full stack it lags them by a few cm, which is all a door leaves.
#pragma once

#include "kiwi_controller/planners/planner_limits.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace kiwi_controller {
namespace planners {

struct ContactGuardParams {
  double footprint_radius_m = 0.35;
  double clearance_m = 0.02;           ///< kept beyond the footprint (laser noise, sampling)
  double braking_fraction = 0.5;       ///< of φ_a's least linear braking rate, the rate counted on
  double period_s = 0.1;               ///< τ: how long a command is held
};

std::string validate(const ContactGuardParams& params);

class ContactGuard {
 public:
  explicit ContactGuard(const ContactGuardParams& params);
  /// The braking rate a from φ_a (at the measured twist): braking_fraction × the least
  /// linear rate it allows over 16 directions, never below 0.05 m/s².
  void setLimits(const PlannerLimits& limits);
  double brakingRateMps2() const { return braking_mps2_; }
  /// `q` (base_link) limited as the file comment says; true when it was changed.
  bool limit(const std::vector<Eigen::Vector2d>& points_base, Twist& q);
  int limitedCount() const { return limited_; }

 private:
  ContactGuardParams params_;
  double braking_mps2_ = 0.5;
  struct Bound {
    Eigen::Vector2d n;
    double b;
  };
  std::vector<Bound> binding_;  ///< the bounds below the commanded speed (reused)
  int limited_ = 0;
};

}  // namespace planners
}  // namespace kiwi_controller

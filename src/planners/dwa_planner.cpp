#include "kiwi_controller/planners/dwa_planner.hpp"

#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/polytope.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace kiwi_controller {
namespace planners {

std::string validate(const DwaParams& p) {
  std::ostringstream out;
  if (!(p.control_period_s > 0.0)) out << "dwa/control_period_s: must be > 0";
  else if (!(p.horizon_s >= p.control_period_s)) out << "dwa/horizon_s: must be >= the control period (1 / control_rate_hz)";
  else if (!(p.sim_step_s > 0.0 && p.sim_step_s <= p.horizon_s)) out << "dwa/sim_step_s: must be in (0, horizon_s]";
  else if (p.samples_vx < 2 || p.samples_vy < 2 || p.samples_w < 1) out << "dwa/samples_vx, samples_vy, samples_w: need vx, vy >= 2 and w >= 1";
  else if (!(p.robot_radius_m > 0.0)) out << "dwa/robot_radius_m: must be > 0";
  else if (!(p.safety_margin_m >= 0.0)) out << "dwa/safety_margin_m: must be >= 0";
  else if (!(p.crawl_margin_m >= 0.0 && p.crawl_margin_m <= p.safety_margin_m)) out << "dwa/crawl_margin_m: must be in [0, safety_margin_m]";
  else if (!(p.margin_speed_mps > 0.0)) out << "dwa/margin_speed_mps: must be > 0";
  else if (!(p.clearance_cap_m > 0.0)) out << "dwa/clearance_cap_m: must be > 0";
  else if (!(p.braking_fraction > 0.0 && p.braking_fraction <= 1.0)) out << "dwa/braking_fraction: must be in (0, 1]";
  else if (!(p.braking_margin >= 1.0)) out << "dwa/braking_margin: must be >= 1";
  else if (!(p.weight_rotation >= 0.0)) out << "dwa/weight_rotation: must be >= 0";
  else if (!(p.weight_facing >= 0.0)) out << "dwa/weight_facing: must be >= 0";
  else if (!(p.goal_tolerance_m > 0.0)) out << "goal_tolerance_m: must be > 0";
  return out.str();
}

DwaPlanner::DwaPlanner(const DwaParams& params) : params_(params) {}

void DwaPlanner::buildWindow(const PlannerLimits& limits, double dt_s, HalfSpaceSet& window) {
  window.clear();
  // n·(q − q_m)/dt ≤ b  ⇔  n·q ≤ b·dt + n·q_m.
  const HalfSpaceSet& a = limits.acceleration_space;
  for (int i = 0; i < a.size && window.size < HalfSpaceSet::kMaxRows; ++i)
    window.add(a.normal[i], a.offset[i] * dt_s + a.normal[i].dot(limits.measured_twist), a.tag[i].kind, a.tag[i].wheel);
  const HalfSpaceSet& v = limits.velocity_space;
  for (int i = 0; i < v.size && window.size < HalfSpaceSet::kMaxRows; ++i)
    window.add(v.normal[i], v.offset[i], v.tag[i].kind, v.tag[i].wheel);
}

Twist DwaPlanner::brakingTwist(const PlannerLimits& limits, double dt_s) {
  const Twist& qm = limits.measured_twist;
  if (qm.norm() < 1e-9) return Twist::Zero();
  // The largest s ≤ 1 with −s·q_m/dt ∈ φ_a(q_m): q_m scaled down, so the arc stays the same.
  const RayResult r = castRay(limits.acceleration_space, -qm / dt_s);
  const double s = r.entered ? std::min(1.0, std::max(0.0, r.scale)) : 0.0;
  return (1.0 - s) * qm;
}

void DwaPlanner::scoreSample(const Twist& q, const PlannerLimits& limits, const Eigen::Vector2d& goal_base,
                             double goal_distance_m, double current_clearance_m, double stop_speed_mps,
                             DwaSample& out, bool braking_only) const {
  out.twist = q;
  const double radius = params_.robot_radius_m;
  // A sample may not go below the margin — or, when the robot is already inside it, below
  // where it is now (so it can back out).
  const double margin = params_.crawl_margin_m + (params_.safety_margin_m - params_.crawl_margin_m) *
                                                    std::min(1.0, q.head<2>().norm() / params_.margin_speed_mps);
  const double required = std::min(margin, current_clearance_m - 1e-3);
  // Proportional braking from q: rate −s·q with the largest s inside φ_a takes 1/s seconds
  // and follows the same arc, covering the path of the constant twist for half that time.
  // The braking candidate is judged by its stop alone: the horizon is for choosing where to
  // go, and a stop that is clear must stay available (else the admissible set can empty at
  // speed, one period after a sample that was clear for exactly the horizon).
  double check_time = braking_only ? params_.control_period_s : params_.horizon_s;
  if (q.norm() > 1e-9) {
    const RayResult brake = castRay(limits.acceleration_space, -q);
    const double stop_time = brake.entered && brake.scale > 0.0 ? 1.0 / brake.scale : params_.max_check_time_s;
    check_time = std::max(check_time, params_.control_period_s + 0.5 * params_.braking_margin * stop_time);
  }
  check_time = std::min(check_time, params_.max_check_time_s);
  const int steps = static_cast<int>(std::ceil(check_time / params_.sim_step_s - 1e-9));
  double min_clearance = std::numeric_limits<double>::infinity();
  double best_goal_distance = goal_distance_m;
  double best_goal_time = params_.horizon_s;
  double horizon_goal_distance = goal_distance_m;
  for (int k = 1; k <= steps; ++k) {
    const double t = k * params_.sim_step_s;
    const Pose2 p = integrateTwist(Pose2::Zero(), q, t);
    for (const Eigen::Vector2d& o : near_points_) {
      const double c = (p.head<2>() - o).norm() - radius;
      if (c < min_clearance) min_clearance = c;
    }
    if (min_clearance < required) {
      out.admissible = false;
      out.clearance_m = min_clearance;
      out.score = -std::numeric_limits<double>::infinity();
      return;
    }
    if (t <= params_.horizon_s + 1e-9) {
      const double d = (goal_base - p.head<2>()).norm();
      horizon_goal_distance = d;
      if (d < best_goal_distance - 1e-9) {
        best_goal_distance = d;
        best_goal_time = t;
      }
    }
  }
  out.admissible = true;
  out.clearance_m = min_clearance;
  const double speed = q.head<2>().norm();
  // Approach speed: how fast the sample brings the robot to its closest point to the goal;
  // a sample that never comes closer scores how fast it goes away (negative), so speed and
  // clearance alone never pay for driving off.
  const double progress = best_goal_distance < goal_distance_m - 1e-9
                              ? (goal_distance_m - best_goal_distance) / best_goal_time
                              : (goal_distance_m - horizon_goal_distance) / params_.horizon_s;
  const double overspeed = std::max(0.0, speed - stop_speed_mps);
  out.score = params_.weight_progress * progress +
              params_.weight_clearance * std::min(min_clearance, params_.clearance_cap_m) / params_.clearance_cap_m +
              params_.weight_speed * std::min(speed, stop_speed_mps) - params_.weight_overspeed * overspeed -
              params_.weight_rotation * std::abs(q.z()) + (facing_ ? params_.weight_facing * q.x() : 0.0);
}

void DwaPlanner::plan(const DwaInput& input, DwaResult& result, std::vector<DwaSample>* samples) {
  result = DwaResult{};
  if (samples) samples->clear();
  const PlannerLimits& limits = *input.limits;
  const Twist& qm = limits.measured_twist;
  facing_ = input.facing;

  HalfSpaceSet window;
  buildWindow(limits, params_.control_period_s, window);
  const Polytope poly = buildPolytope(window);

  // Goal and obstacles in the current body frame.
  const double c = std::cos(input.pose.z()), s = std::sin(input.pose.z());
  const Eigen::Vector2d dg = input.goal_xy - input.pose.head<2>();
  const Eigen::Vector2d goal_base(c * dg.x() + s * dg.y(), -s * dg.x() + c * dg.y());
  const double goal_distance = goal_base.norm();

  if (poly.vertices.empty()) {
    // The vertex enumeration found no body (a sliver, or no twist satisfies both sets):
    // the closest twist of the window to the measured one if there is any, else the
    // measured twist scaled into φ_v (its direction kept; the rate limit then yields).
    result.window_empty = true;
    Eigen::Vector3d closest;
    if (projectOntoPolytope(window, qm, Eigen::Vector3d::Ones(), closest) && window.contains(closest, 1e-9)) {
      result.command = closest;
      return;
    }
    // Relax φ_a's rows by the smallest t (bisection) that leaves a twist inside φ_v; holding
    // q_m instead can keep the robot in a twist no rate makes safe (a spin at speed).
    double lo = 0.0, hi = 0.1;
    HalfSpaceSet relaxed;
    auto relax = [&](double t) {
      PlannerLimits l = limits;
      for (int i = 0; i < l.acceleration_space.size; ++i) l.acceleration_space.offset[i] += t;
      buildWindow(l, params_.control_period_s, relaxed);
      return projectOntoPolytope(relaxed, qm, Eigen::Vector3d::Ones(), closest) && relaxed.contains(closest, 1e-9);
    };
    while (!relax(hi) && hi < 1e4) hi *= 2.0;
    for (int k = 0; k < 30 && hi < 1e4; ++k) {
      const double mid = 0.5 * (lo + hi);
      (relax(mid) ? hi : lo) = mid;
    }
    if (hi < 1e4 && relax(hi)) {
      result.command = closest;
      result.window_relaxation_mps2 = hi;
    } else {
      const double lambda = castRay(limits.velocity_space, qm).scale;
      result.command = qm * std::min(1.0, std::isfinite(lambda) ? lambda : 1.0);
    }
    return;
  }

  Eigen::Vector3d lo = poly.vertices.front(), hi = lo;
  for (const Eigen::Vector3d& v : poly.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  result.window_min = lo;
  result.window_max = hi;

  candidates_.clear();
  for (int i = 0; i < params_.samples_vx; ++i)
    for (int j = 0; j < params_.samples_vy; ++j)
      for (int k = 0; k < params_.samples_w; ++k) {
        const double fx = static_cast<double>(i) / (params_.samples_vx - 1);
        const double fy = static_cast<double>(j) / (params_.samples_vy - 1);
        const double fw = params_.samples_w > 1 ? static_cast<double>(k) / (params_.samples_w - 1) : 0.5;
        const Twist q(lo.x() + fx * (hi.x() - lo.x()), lo.y() + fy * (hi.y() - lo.y()), lo.z() + fw * (hi.z() - lo.z()));
        if (window.contains(q, 1e-9)) candidates_.push_back(q);
      }
  for (const Eigen::Vector3d& v : poly.vertices)
    if (window.contains(v, 1e-9)) candidates_.push_back(v);
  // The slowest twist of the window (where a stop heads), for the goal and for emergencies.
  Eigen::Vector3d slowest;
  const bool have_slowest = projectOntoPolytope(window, Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, 1.0, 0.3), slowest);
  if (have_slowest && window.contains(slowest, 1e-9)) candidates_.push_back(slowest);
  // The proportional brake of q_m: on the arc the last command's stop was checked along.
  const Twist brake = brakingTwist(limits, params_.control_period_s);
  const bool brake_inside = window.contains(brake, 1e-6);
  result.samples_inside = static_cast<int>(candidates_.size()) + (brake_inside ? 1 : 0);

  if (input.final_goal && goal_distance < params_.goal_tolerance_m && qm.head<2>().norm() < params_.stopped_speed_mps) {
    result.goal_reached = true;
    result.found = have_slowest;
    result.command = have_slowest ? Twist(slowest) : qm;
    return;
  }

  // Only points the footprint can reach within the horizon matter.
  double v_reach = 0.0;
  for (const Eigen::Vector3d& v : poly.vertices) v_reach = std::max(v_reach, v.head<2>().norm());
  const double reach = v_reach * params_.max_check_time_s + params_.robot_radius_m + params_.clearance_cap_m;
  near_points_.clear();
  double current_clearance = std::numeric_limits<double>::infinity();
  if (input.obstacles_base) {
    for (const Eigen::Vector2d& o : *input.obstacles_base) {
      const double d = o.norm();
      current_clearance = std::min(current_clearance, d - params_.robot_radius_m);
      if (d <= reach) near_points_.push_back(o);
    }
  }

  // The deceleration the approach-speed cap assumes: the smallest linear reserve over
  // directions at the measured twist (ξ = 0), times braking_fraction.
  double decel = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 16; ++k)
    decel = std::min(decel, linearReserveAtAngular(limits.acceleration_space, k * 3.14159265358979 / 8.0, 0.0));
  if (!std::isfinite(decel) || decel <= 0.0) decel = 0.05;  // 0 ∉ φ_a: assume a crawl
  result.braking_decel_mps2 = params_.braking_fraction * decel;
  const double stop_distance = input.stop_distance_m >= 0.0 ? input.stop_distance_m : goal_distance;
  const double stop_speed = std::sqrt(2.0 * result.braking_decel_mps2 *
                                      std::max(0.0, stop_distance - 0.5 * params_.goal_tolerance_m));

  DwaSample best;
  best.score = -std::numeric_limits<double>::infinity();
  DwaSample sample;
  for (std::size_t i = 0; i <= candidates_.size(); ++i) {
    const bool braking = i == candidates_.size();
    if (braking && !brake_inside) break;
    scoreSample(braking ? brake : candidates_[i], limits, goal_base, goal_distance, current_clearance, stop_speed,
                sample, braking);
    if (samples) samples->push_back(sample);
    if (!sample.admissible) continue;
    ++result.samples_admissible;
    if (sample.score > best.score) best = sample;
  }

  if (result.samples_admissible == 0) {
    // Every motion runs into the margin: brake along the current arc as hard as φ_a allows
    // (the path the previous command's stop was checked on; the window's slowest twist
    // turns the velocity and can sweep the footprint into what the stop avoided).
    result.found = false;
    result.braking = true;
    result.command = brake_inside ? brake : (have_slowest ? Twist(slowest) : qm);
    return;
  }
  result.found = true;
  result.command = best.twist;
  const int steps = static_cast<int>(std::ceil(params_.horizon_s / params_.sim_step_s - 1e-9));
  for (int k = 0; k <= steps; ++k) result.best_path.push_back(integrateTwist(input.pose, best.twist, k * params_.sim_step_s));
}

}  // namespace planners
}  // namespace kiwi_controller

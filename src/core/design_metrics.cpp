#include "kiwi_controller/core/design_metrics.hpp"

#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/polytope.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

namespace kiwi_controller {

namespace {

double degrees(double radians) {
  double d = radians * 180.0 / M_PI;
  if (d < 0.0) d += 360.0;
  return d >= 360.0 ? d - 360.0 : d;
}

double sphericityOf(const HalfSpaceSet& set, double angular_scale) {
  const Polytope poly = buildPolytope(set, Eigen::Vector3d(1.0, 1.0, angular_scale));
  return poly.bounded ? sphericity(poly.volume, poly.surface_area) : 0.0;
}

// The scale s > 0 that maximises Ψ(s), by golden-section search on log s.
double mostCubicScale(const HalfSpaceSet& set, double guess) {
  const std::function<double(double)> psi = [&](double log_s) { return sphericityOf(set, std::exp(log_s)); };
  double lo = std::log(guess) - std::log(100.0), hi = std::log(guess) + std::log(100.0);
  const double ratio = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = hi - ratio * (hi - lo), x2 = lo + ratio * (hi - lo);
  double f1 = psi(x1), f2 = psi(x2);
  for (int iteration = 0; iteration < 80 && hi - lo > 1e-12; ++iteration) {
    if (f1 < f2) {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + ratio * (hi - lo);
      f2 = psi(x2);
    } else {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - ratio * (hi - lo);
      f1 = psi(x1);
    }
  }
  return std::exp(0.5 * (lo + hi));
}

void slipSpaceAtRest(const RobotModel& model, HalfSpaceSet& set) {
  AccelerationSets slip_only;
  slip_only.tip_over = slip_only.torque = false;
  buildAccelerationSpace(model, Twist::Zero(), model.params.usableFriction(), slip_only, set);
}

}  // namespace

double velocityAngularScale(const RobotModel& model) {
  HalfSpaceSet set;
  buildVelocitySpace(model, set);
  return mostCubicScale(set, std::sqrt(2.0) * model.base_radius_m);
}

double accelerationAngularScale(const RobotModel& model) {
  RobotParams flat = model.params;
  flat.cog_m.z() = 0.0;
  const RobotModelResult reference = buildRobotModel(flat);
  if (!reference.ok() || !reference.model.has_dynamics) return 0.0;
  HalfSpaceSet set;
  slipSpaceAtRest(reference.model, set);
  const double guess = model.params.inertia_z_kgm2 / (std::sqrt(2.0) * model.params.mass_kg * model.base_radius_m);
  return mostCubicScale(set, guess);
}

double slipSphericity(const RobotModel& model, double angular_scale) {
  HalfSpaceSet set;
  slipSpaceAtRest(model, set);
  return sphericityOf(set, angular_scale);
}

ExtremeAcceleration extremeAccelerations(const RobotModel& model) {
  HalfSpaceSet set;
  buildAccelerationSpace(model, Twist::Zero(), model.params.usableFriction(), AccelerationSets{}, set);
  ExtremeAcceleration result;
  // Shortest boundary vector of the ξ = 0 section: the nearest supporting line.
  result.min_mps2 = kUnbounded;
  for (int j = 0; j < set.size; ++j) {
    const Eigen::Vector2d n = set.normal[j].head<2>();
    const double norm = n.norm();
    if (norm < 1e-12) continue;
    const double distance = set.offset[j] / norm;
    if (distance < result.min_mps2 - 1e-12) {
      result.min_mps2 = distance;
      result.min_direction_deg = degrees(std::atan2(n.y(), n.x()));
    }
  }
  // Longest: the farthest vertex of the section polygon.
  const Polygon2 section = sectionAtZeroAngular(set);
  for (const auto& v : section.vertices) {
    if (v.norm() > result.max_mps2 + 1e-12) {
      result.max_mps2 = v.norm();
      result.max_direction_deg = degrees(std::atan2(v.y(), v.x()));
    }
  }
  return result;
}

DesignReport designReport(const RobotModel& model, double initial_speed_mps) {
  DesignReport report;
  HalfSpaceSet velocity;
  buildVelocitySpace(model, velocity);
  report.velocity_angular_scale_m = velocityAngularScale(model);
  const Polytope vpoly = buildPolytope(velocity, Eigen::Vector3d(1.0, 1.0, report.velocity_angular_scale_m));
  report.velocity_volume = vpoly.volume;
  report.velocity_area = vpoly.surface_area;
  report.psi_velocity = sphericity(vpoly.volume, vpoly.surface_area);

  report.acceleration_angular_scale_m = accelerationAngularScale(model);
  HalfSpaceSet slip;
  slipSpaceAtRest(model, slip);
  const Polytope spoly = buildPolytope(slip, Eigen::Vector3d(1.0, 1.0, report.acceleration_angular_scale_m));
  report.slip_volume = spoly.volume;
  report.slip_area = spoly.surface_area;
  report.psi_acceleration_slip = spoly.bounded ? sphericity(spoly.volume, spoly.surface_area) : 0.0;

  report.accel = extremeAccelerations(model);
  report.braking_distance_m = initial_speed_mps * initial_speed_mps / (2.0 * report.accel.min_mps2);
  report.climb_angle_deg = std::atan(report.accel.max_mps2 / model.params.gravity_mps2) * 180.0 / M_PI;
  report.circular_path_marginal_distance_m = thesis1MarginalDistance(model.base_radius_m);
  report.travel_time_ratio_1m = thesis1TravelTimeRatio(model.base_radius_m, 1.0);
  return report;
}

double thesis1MarginalAngle() {
  // Newton on f(α) = 4 sin(α/2) − √3 α from the right of the root.
  double alpha = 2.0;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const double f = 4.0 * std::sin(alpha / 2.0) - std::sqrt(3.0) * alpha;
    const double df = 2.0 * std::cos(alpha / 2.0) - std::sqrt(3.0);
    const double step = f / df;
    alpha -= step;
    if (std::abs(step) < 1e-15) break;
  }
  return alpha;
}

double thesis1MarginalDistance(double base_radius_m) {
  return 8.0 * base_radius_m * std::sin(thesis1MarginalAngle() / 2.0);
}

double thesis1TravelTimeRatio(double base_radius_m, double distance_m) {
  const double chord_max = 8.0 * base_radius_m;  // 2R with R = 4r (eq. 15)
  if (!(distance_m > 0.0) || distance_m > chord_max) return 0.0;
  const double alpha = 2.0 * std::asin(distance_m / chord_max);  // eq. (16)
  const double arc = 4.0 * base_radius_m * alpha;                 // eq. (17)
  // Arc at 4/3 v_max (eq. 12) against the straight line at 2√3/3 v_max (eq. 10).
  return (arc * 3.0 / 4.0) / (distance_m * 3.0 / (2.0 * std::sqrt(3.0)));
}

}  // namespace kiwi_controller

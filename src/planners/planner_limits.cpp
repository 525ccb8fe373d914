#include "kiwi_controller/planners/planner_limits.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace kiwi_controller {
namespace planners {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

namespace {
// One table for both directions: a mode's name is what parseLimitMode reads.
constexpr std::pair<LimitMode, const char*> kLimitModeNames[] = {
    {LimitMode::kPhaseSpace, "phase"}, {LimitMode::kConstantWorst, "worst"}, {LimitMode::kConstantAverage, "average"}};
}  // namespace

const char* limitModeName(LimitMode mode) {
  for (const auto& entry : kLimitModeNames)
    if (entry.first == mode) return entry.second;
  return "?";
}

bool parseLimitMode(const std::string& text, LimitMode& mode) {
  for (const auto& entry : kLimitModeNames)
    if (text == entry.second) {
      mode = entry.first;
      return true;
    }
  return false;
}

void constantPrism(double linear_limit, double angular_limit, HalfSpaceSet& out) {
  out.clear();
  // Inscribed polygon: vertices on the circle, so the polygon lies inside the disc.
  const double apothem = linear_limit * std::cos(kPi / kDiscSides);
  for (int k = 0; k < kDiscSides; ++k) {
    const double a = (k + 0.5) * 2.0 * kPi / kDiscSides;
    out.add(Eigen::Vector3d(std::cos(a), std::sin(a), 0.0), apothem, ConstraintKind::kNone, -1);
  }
  out.add(Eigen::Vector3d(0.0, 0.0, 1.0), angular_limit, ConstraintKind::kNone, -1);
  out.add(Eigen::Vector3d(0.0, 0.0, -1.0), angular_limit, ConstraintKind::kNone, -1);
}

double linearReserveAtAngular(const HalfSpaceSet& set, double angle_rad, double omega) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  double best = kUnbounded;
  for (int i = 0; i < set.size; ++i) {
    const Eigen::Vector3d& n = set.normal[i];
    const double room = set.offset[i] - n.z() * omega;
    if (room < 0.0) return 0.0;
    const double along = n.x() * c + n.y() * s;
    if (along > 1e-12) best = std::min(best, room / along);
  }
  return best;
}

LimitsProvider::LimitsProvider(const RobotModel& model, const LimitsConfig& config)
    : model_(model), config_(config) {
  buildVelocitySpace(model_, velocity_space_);
  if (config_.mode == LimitMode::kPhaseSpace) return;

  const int n = std::max(8, config_.direction_samples);
  const double omega_max = castRay(velocity_space_, Eigen::Vector3d(0, 0, 1)).scale;
  HalfSpaceSet accel;
  buildAccelerationSpace(model_, Twist::Zero(), config_.friction, config_.sets, accel);
  const double xi_max = std::min(castRay(accel, Eigen::Vector3d(0, 0, 1)).scale,
                                 castRay(accel, Eigen::Vector3d(0, 0, -1)).scale);
  constant_.angular_speed_radps = config_.angular_speed_fraction * omega_max;
  constant_.angular_accel_radps2 = config_.angular_accel_fraction * xi_max;

  if (config_.mode == LimitMode::kConstantAverage) {
    // Mean over directions at ω = 0 and, for rates, at rest with ξ = 0.
    double v_sum = 0.0, a_sum = 0.0;
    for (int k = 0; k < n; ++k) {
      const double a = 2.0 * kPi * k / n;
      v_sum += linearReserveAtAngular(velocity_space_, a, 0.0);
      a_sum += linearReserveAtAngular(accel, a, 0.0);
    }
    constant_.linear_speed_mps = v_sum / n;
    constant_.linear_accel_mps2 = a_sum / n;
    return;
  }

  // Worst direction: the whole prism (both signs of ω, ξ) must fit inside φ_v, and the rate
  // prism inside φ_a at every twist of the velocity prism (sampled on its boundary, where
  // the turning terms and the rim speeds are largest, and at rest).
  const double w = constant_.angular_speed_radps;
  double v_worst = kUnbounded;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * kPi * k / n;
    v_worst = std::min({v_worst, linearReserveAtAngular(velocity_space_, a, w),
                        linearReserveAtAngular(velocity_space_, a, -w)});
  }
  // The prism's polygon is inscribed in the disc of radius v_worst: every vertex (|v| = V,
  // ω = ±W) was checked above, so the convex prism lies in φ_v.
  constant_.linear_speed_mps = v_worst;

  const double xi = constant_.angular_accel_radps2;
  double a_worst = kUnbounded;
  const int twist_dirs = 16;
  HalfSpaceSet at_twist;
  for (int j = -1; j < twist_dirs; ++j) {
    for (double omega : {-w, 0.0, w}) {
      for (double scale : {0.5, 1.0}) {
        Twist q(0.0, 0.0, omega);
        if (j >= 0) {
          const double b = 2.0 * kPi * j / twist_dirs;
          q.x() = scale * v_worst * std::cos(b);
          q.y() = scale * v_worst * std::sin(b);
        }
        buildAccelerationSpace(model_, q, config_.friction, config_.sets, at_twist);
        for (int k = 0; k < n; k += 4) {
          const double a = 2.0 * kPi * k / n;
          a_worst = std::min({a_worst, linearReserveAtAngular(at_twist, a, xi),
                              linearReserveAtAngular(at_twist, a, -xi)});
        }
      }
    }
  }
  // A little below the sampled minimum for the directions between the samples.
  constant_.linear_accel_mps2 = 0.95 * std::max(0.0, a_worst);
}

void LimitsProvider::update(const Twist& measured_twist, PlannerLimits& out) const {
  out.measured_twist = measured_twist;
  if (config_.mode == LimitMode::kPhaseSpace) {
    out.velocity_space = velocity_space_;
    buildAccelerationSpace(model_, measured_twist, config_.friction, config_.sets, out.acceleration_space);
    return;
  }
  constantPrism(constant_.linear_speed_mps, constant_.angular_speed_radps, out.velocity_space);
  constantPrism(constant_.linear_accel_mps2, constant_.angular_accel_radps2, out.acceleration_space);
}

Pose2 integrateTwist(const Pose2& pose, const Twist& twist, double dt_s) {
  const double w = twist.z();
  const double dth = w * dt_s;
  // Displacement in the start body frame: exact for a constant body twist.
  double dx, dy;
  if (std::abs(dth) < 1e-9) {
    dx = twist.x() * dt_s;
    dy = twist.y() * dt_s;
  } else {
    const double s = std::sin(dth) / w, c = (1.0 - std::cos(dth)) / w;
    dx = s * twist.x() - c * twist.y();
    dy = c * twist.x() + s * twist.y();
  }
  const double ct = std::cos(pose.z()), st = std::sin(pose.z());
  return Pose2(pose.x() + ct * dx - st * dy, pose.y() + st * dx + ct * dy, pose.z() + dth);
}

bool rateSlips(const RobotModel& model, const Twist& q0, const Twist& q1, double dt_s, double mu) {
  AccelerationSets slip_only;
  slip_only.tip_over = false;
  slip_only.torque = false;
  HalfSpaceSet set;
  buildAccelerationSpace(model, q0, mu, slip_only, set);
  return !set.contains((q1 - q0) / dt_s, 1e-9);
}

}  // namespace planners
}  // namespace kiwi_controller

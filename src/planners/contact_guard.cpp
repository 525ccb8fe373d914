#include "kiwi_controller/planners/contact_guard.hpp"

#include "kiwi_controller/core/halfspaces.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kiwi_controller {
namespace planners {

std::string validate(const ContactGuardParams& p) {
  std::ostringstream out;
  if (!(p.footprint_radius_m > 0.0)) out << "footprint_radius_m: must be > 0";
  else if (!(p.clearance_m >= 0.0)) out << "clearance_m: must be >= 0";
  else if (!(p.braking_fraction > 0.0 && p.braking_fraction <= 1.0)) out << "braking_fraction: must be in (0, 1]";
  else if (!(p.period_s >= 0.0)) out << "period_s: must be >= 0";
  return out.str();
}

ContactGuard::ContactGuard(const ContactGuardParams& params) : params_(params) { binding_.reserve(64); }

void ContactGuard::setLimits(const PlannerLimits& limits) {
  double least = kUnbounded;
  for (int k = 0; k < 16; ++k) {
    const double d = 2.0 * M_PI * k / 16;
    const RayResult r = castRay(limits.acceleration_space, Eigen::Vector3d(std::cos(d), std::sin(d), 0.0));
    least = std::min(least, r.entered ? r.scale : 0.0);
  }
  braking_mps2_ = std::max(0.05, params_.braking_fraction * (std::isfinite(least) ? least : 1.0));
}

bool ContactGuard::limit(const std::vector<Eigen::Vector2d>& points, Twist& q) {
  const Eigen::Vector2d v0(q.x(), q.y());
  const double speed = v0.norm();
  if (speed < 1e-9) return false;
  const double a = braking_mps2_, at = a * params_.period_s, r = params_.footprint_radius_m + params_.clearance_m;
  binding_.clear();
  bool violated = false;
  for (const Eigen::Vector2d& p : points) {
    const double d = p.norm();
    if (d < 1e-9) continue;
    const double gap = std::max(0.0, d - r);
    const double b = -at + std::sqrt(at * at + 2.0 * a * gap);
    if (b >= speed) continue;  // cannot bind (see the header)
    const Eigen::Vector2d n = p / d;
    binding_.push_back({n, b});
    violated |= n.dot(v0) > b + 1e-12;
  }
  if (!violated) return false;
  // The nearest velocity keeping every bound: the best of the projections onto single
  // bounds and the corners of two, among those that keep all; zero keeps all.
  auto keepsAll = [&](const Eigen::Vector2d& v) {
    for (const Bound& k : binding_)
      if (k.n.dot(v) > k.b + 1e-9) return false;
    return true;
  };
  Eigen::Vector2d best = Eigen::Vector2d::Zero();
  double best_d2 = v0.squaredNorm();
  auto consider = [&](const Eigen::Vector2d& v) {
    const double d2 = (v - v0).squaredNorm();
    if (d2 < best_d2 && keepsAll(v)) {
      best = v;
      best_d2 = d2;
    }
  };
  for (const Bound& k : binding_) {
    const double over = k.n.dot(v0) - k.b;
    if (over > 0.0) consider(v0 - over * k.n);
  }
  for (std::size_t i = 0; i < binding_.size(); ++i)
    for (std::size_t j = i + 1; j < binding_.size(); ++j) {
      const Bound &u = binding_[i], &w = binding_[j];
      const double det = u.n.x() * w.n.y() - u.n.y() * w.n.x();
      if (std::abs(det) < 1e-9) continue;
      consider(Eigen::Vector2d((u.b * w.n.y() - w.b * u.n.y()) / det, (u.n.x() * w.b - w.n.x() * u.b) / det));
    }
  q.x() = best.x();
  q.y() = best.y();
  ++limited_;
  return true;
}

}  // namespace planners
}  // namespace kiwi_controller

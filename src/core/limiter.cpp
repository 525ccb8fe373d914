#include "kiwi_controller/core/limiter.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>

namespace kiwi_controller {

namespace {

constexpr double kInsideTolerance = 1e-9;

// Worst violation of the set in length units (each row scaled by 1/|n|), so rows of
// forces and of speeds share one tolerance.
double normalizedViolation(const HalfSpaceSet& set, const Eigen::Vector3d& x) {
  double worst = -kUnbounded;
  for (int j = 0; j < set.size; ++j) {
    const double norm = set.normal[j].norm();
    if (norm == 0.0) {
      worst = std::max(worst, -set.offset[j]);
      continue;
    }
    worst = std::max(worst, (set.normal[j].dot(x) - set.offset[j]) / norm);
  }
  return worst;
}

bool feasible(const HalfSpaceSet& set, const Eigen::Vector3d& x) {
  return normalizedViolation(set, x) <= kInsideTolerance * (1.0 + x.norm());
}

void appendRows(const HalfSpaceSet& from, int first, int last, HalfSpaceSet& to) {
  for (int j = first; j < last; ++j) to.add(from.normal[j], from.offset[j], from.tag[j].kind, from.tag[j].wheel);
}

// Velocity rows ±J_i (measured + dt·a) ≤ v_max,i in rate coordinates a.
void appendVelocityRowsAsRates(const HalfSpaceSet& velocity, const Twist& measured, double dt,
                               HalfSpaceSet& to) {
  for (int j = 0; j < velocity.size; ++j)
    to.add(velocity.normal[j], (velocity.offset[j] - velocity.normal[j].dot(measured)) / dt,
           velocity.tag[j].kind, velocity.tag[j].wheel);
}

double finiteOr(double value, double fallback) { return std::isfinite(value) ? value : fallback; }

// A target already inside needs no projection (both projections start here).
bool keepIfInside(const HalfSpaceSet& set, const Eigen::Vector3d& target, Eigen::Vector3d& out) {
  if (!feasible(set, target)) return false;
  out = target;
  return true;
}

}  // namespace

bool projectOntoPolytope(const HalfSpaceSet& set, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& weights, Eigen::Vector3d& out) {
  if (keepIfInside(set, target, out)) return true;
  // Dual active set (Goldfarb–Idnani) for the Euclidean projection of u = W·target onto
  // {y : a_j·y ≤ b_j}, a_j = n_j / W, in y = W x. Invariant: y is the projection of u onto
  // the planes of the active rows (linearly independent, at most three), with multipliers
  // λ ≥ 0 and y = u − Σ λ_i a_i. Each round takes the most violated row p and raises λ_p
  // along the step that keeps the active rows tight: y moves along z, the part of a_p off
  // their span, and their multipliers by −t·r (a_p = z + Σ r_i a_i). A multiplier reaching
  // zero drops its row (a partial step); the full step makes p tight and active. The
  // first y with no violated row is the projection. z = 0 with no r_i > 0: the set is empty.
  const Eigen::Vector3d inv_w = weights.cwiseInverse();
  const Eigen::Vector3d u = weights.cwiseProduct(target);
  const int m = set.size;
  std::array<Eigen::Vector3d, HalfSpaceSet::kMaxRows> a;  // the rows in y coordinates, once
  std::array<double, HalfSpaceSet::kMaxRows> a_norm;
  for (int j = 0; j < m; ++j) {
    a[j] = inv_w.cwiseProduct(set.normal[j]);
    a_norm[j] = a[j].norm();
  }
  int active[3];
  double lambda[3];
  int count = 0;
  Eigen::Vector3d y = u;
  for (int round = 0; round < 8 * m + 16; ++round) {
    int p = -1;
    double worst = 0.0;
    for (int j = 0; j < m; ++j) {
      const double violation = a_norm[j] > 0.0 ? (a[j].dot(y) - set.offset[j]) / a_norm[j] : -set.offset[j];
      if (violation > worst) {
        worst = violation;
        p = j;
      }
    }
    if (p < 0 || worst <= kInsideTolerance * (1.0 + y.norm())) {
      out = inv_w.cwiseProduct(y);
      return true;
    }
    const Eigen::Vector3d& a_p = a[p];
    if (a_norm[p] == 0.0) return false;  // 0 ≤ b with b < 0
    double lambda_p = 0.0;
    for (;;) {
      // r: coefficients of a_p's projection onto the active rows' span; z: the rest.
      Eigen::Vector3d r = Eigen::Vector3d::Zero();
      Eigen::Vector3d z = a_p;
      if (count > 0) {
        Eigen::Matrix3d gram = Eigen::Matrix3d::Identity();
        Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
        for (int i = 0; i < count; ++i) {
          rhs(i) = a[active[i]].dot(a_p);
          for (int k = 0; k < count; ++k) gram(i, k) = a[active[i]].dot(a[active[k]]);
        }
        r.head(count) = gram.topLeftCorner(count, count).ldlt().solve(rhs.head(count));
        for (int i = 0; i < count; ++i) z -= r(i) * a[active[i]];
      }
      const bool independent = z.squaredNorm() > 1e-12 * a_p.squaredNorm();
      // Partial step: the first active multiplier that reaches zero.
      double t_partial = kUnbounded;
      int drop = -1;
      for (int i = 0; i < count; ++i) {
        if (r(i) > 1e-12 && lambda[i] / r(i) < t_partial) {
          t_partial = lambda[i] / r(i);
          drop = i;
        }
      }
      if (!independent && drop < 0) return false;  // p cannot be met with the active rows: empty
      const double t_full = independent ? (a_p.dot(y) - set.offset[p]) / z.squaredNorm() : kUnbounded;
      const double t = std::min(t_full, t_partial);
      y -= t * z;
      for (int i = 0; i < count; ++i) lambda[i] -= t * r(i);
      lambda_p += t;
      if (t_full <= t_partial) {
        active[count] = p;
        lambda[count] = lambda_p;
        ++count;
        break;
      }
      // Drop the row whose multiplier reached zero and go on raising λ_p.
      for (int i = drop; i + 1 < count; ++i) {
        active[i] = active[i + 1];
        lambda[i] = lambda[i + 1];
      }
      --count;
    }
  }
  // Not settled within the bound (numerically degenerate input): the exhaustive search.
  return projectOntoPolytopeByEnumeration(set, target, weights, out);
}

bool projectOntoPolytopeByEnumeration(const HalfSpaceSet& set, const Eigen::Vector3d& target,
                                      const Eigen::Vector3d& weights, Eigen::Vector3d& out) {
  if (keepIfInside(set, target, out)) return true;
  // In y = W x the metric is Euclidean and row j reads (n_j / W) · y ≤ b_j.
  const Eigen::Vector3d inv_w = weights.cwiseInverse();
  const Eigen::Vector3d t = weights.cwiseProduct(target);
  double best = kUnbounded;
  auto consider = [&](const Eigen::Vector3d& y) {
    const Eigen::Vector3d x = inv_w.cwiseProduct(y);
    const double distance = (y - t).squaredNorm();
    if (distance < best && feasible(set, x)) {
      best = distance;
      out = x;
    }
  };
  const int m = set.size;
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector3d ni = inv_w.cwiseProduct(set.normal[i]);
    const double nn = ni.squaredNorm();
    if (nn == 0.0) continue;
    consider(t - (ni.dot(t) - set.offset[i]) / nn * ni);
  }
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector3d ni = inv_w.cwiseProduct(set.normal[i]);
    for (int j = i + 1; j < m; ++j) {
      const Eigen::Vector3d nj = inv_w.cwiseProduct(set.normal[j]);
      Eigen::Matrix2d gram;
      gram << ni.dot(ni), ni.dot(nj), ni.dot(nj), nj.dot(nj);
      const double det = gram.determinant();
      if (std::abs(det) <= 1e-12 * gram(0, 0) * gram(1, 1)) continue;  // parallel planes
      const Eigen::Vector2d residual(ni.dot(t) - set.offset[i], nj.dot(t) - set.offset[j]);
      const Eigen::Vector2d mult = gram.inverse() * residual;
      consider(t - mult(0) * ni - mult(1) * nj);
    }
  }
  for (int i = 0; i < m; ++i) {
    for (int j = i + 1; j < m; ++j) {
      for (int k = j + 1; k < m; ++k) {
        Eigen::Matrix3d rows;
        rows.row(0) = inv_w.cwiseProduct(set.normal[i]).transpose();
        rows.row(1) = inv_w.cwiseProduct(set.normal[j]).transpose();
        rows.row(2) = inv_w.cwiseProduct(set.normal[k]).transpose();
        const double det = rows.determinant();
        const double scale = rows.row(0).norm() * rows.row(1).norm() * rows.row(2).norm();
        if (std::abs(det) <= 1e-10 * scale) continue;
        consider(rows.inverse() * Eigen::Vector3d(set.offset[i], set.offset[j], set.offset[k]));
      }
    }
  }
  return best < kUnbounded;
}

LimiterWorkspace::LimiterWorkspace(const RobotModel& model) { buildVelocitySpace(model, velocity_space); }

void limiterStep(const RobotModel& model, const LimiterInput& input, LimiterWorkspace& ws,
                 LimiterOutput& out) {
  const Twist& measured = input.measured_twist;
  // Preconditions the node checks; here they only keep the output finite and safe.
  const double dt = (input.dt_s > 0.0 && std::isfinite(input.dt_s)) ? input.dt_s : 1e-3;
  const Twist requested = input.requested_twist.allFinite() ? input.requested_twist : Twist::Zero();
  out.projected = out.torque_relaxed = out.velocity_relaxed = out.extra_relaxed = false;
  Reserves& r = out.reserves;

  // 1. Velocity limiter on the request (eq. 4), keeping its direction.
  const RayResult velocity_ray = castRay(ws.velocity_space, requested);
  r.lambda = velocity_ray.scale;
  r.velocity_binding = velocity_ray.binding_row >= 0 ? ws.velocity_space.tag[velocity_ray.binding_row]
                                                     : ConstraintTag{};
  // 1b. …and into the twists the robot can hold while turning (beyond the thesis).
  const double friction = model.params.usableFriction();
  r.lambda_turn = turningReserve(model, requested, friction, &r.turning_binding);
  const Twist target = requested * std::min({1.0, r.lambda, r.lambda_turn});

  // 2. Acceleration space at the measured twist, and the reserves of the requested rate.
  ws.rows = buildAccelerationSpace(model, measured, friction, AccelerationSets{}, ws.acceleration_space);
  const HalfSpaceSet& accel = ws.acceleration_space;
  out.requested_accel = (target - measured) / dt;
  const Twist& a_req = out.requested_accel;
  const RayResult slip = castRay(accel, a_req, ws.rows.slip_begin, ws.rows.slip_end);
  const RayResult tip = castRay(accel, a_req, ws.rows.tip_begin, ws.rows.tip_end);
  const RayResult torque = castRay(accel, a_req, ws.rows.torque_begin, ws.rows.torque_end);
  r.sigma_slip = slip.scale;
  r.sigma_tip = tip.scale;
  r.sigma_torque = torque.scale;
  const RayResult* binding = &slip;
  if (tip.scale < binding->scale) binding = &tip;
  if (torque.scale < binding->scale) binding = &torque;
  r.sigma = binding->scale;
  r.acceleration_binding = binding->binding_row >= 0 ? accel.tag[binding->binding_row] : ConstraintTag{};
  r.sigma_slip_thesis = thesisFrictionReserve(model, a_req, friction);

  double worst_offset = kUnbounded;
  for (int j = 0; j < accel.size; ++j) worst_offset = std::min(worst_offset, accel.offset[j]);
  r.zero_accel_feasible = worst_offset >= -kInsideTolerance;
  const bool measured_in_velocity_space = feasible(ws.velocity_space, measured);

  const HalfSpaceSet* extra = input.extra_rows != nullptr && input.extra_rows->size > 0 ? input.extra_rows : nullptr;
  bool scaled = r.zero_accel_feasible && measured_in_velocity_space && std::isfinite(a_req.squaredNorm());
  if (scaled) {
    // 3a. The thesis's way: scale the rate, keep its direction (Fig. 43a).
    out.limited_accel = a_req * std::min(1.0, r.sigma);
    scaled = extra == nullptr || feasible(*extra, out.limited_accel);
  }
  if (!scaled) {
    // 3b. Closest feasible rate; angular rate weighted by the base radius (m/s² scale).
    out.projected = true;
    const Eigen::Vector3d weights(1.0, 1.0, std::max(model.base_radius_m, 1e-3));
    HalfSpaceSet& combined = ws.combined;
    // Relaxed in this order: the extra rows, the motor limits, the velocity space.
    auto attempt = [&](bool with_extra, bool with_torque, bool with_velocity) {
      combined.clear();
      appendRows(accel, ws.rows.slip_begin, ws.rows.tip_end, combined);
      if (with_torque) appendRows(accel, ws.rows.torque_begin, ws.rows.torque_end, combined);
      if (with_velocity) appendVelocityRowsAsRates(ws.velocity_space, measured, dt, combined);
      if (with_extra && extra != nullptr &&
          combined.size + extra->size <= HalfSpaceSet::kMaxRows)
        appendRows(*extra, 0, extra->size, combined);
      return projectOntoPolytope(combined, a_req, weights, out.limited_accel);
    };
    bool found = extra != nullptr && attempt(true, true, true);
    if (!found) {
      out.extra_relaxed = extra != nullptr;
      found = attempt(false, true, true);
    }
    if (!found) {
      out.torque_relaxed = true;
      found = attempt(false, false, true);
    }
    if (!found) {
      out.velocity_relaxed = true;
      found = attempt(false, false, false);
    }
    if (!found) {
      // Slip ∩ tip-over always holds the rate whose CoG acceleration is zero.
      const Eigen::Vector3d k0 = cogAcceleration(model, measured, Twist::Zero());
      out.limited_accel = Twist(-k0.x(), -k0.y(), 0.0);
    }
  }
  for (int k = 0; k < 3; ++k) out.limited_accel(k) = finiteOr(out.limited_accel(k), 0.0);
  out.limited_twist = measured + out.limited_accel * dt;
  inverseKinematics(model, out.limited_twist, out.wheel_speeds_mps);
}

}  // namespace kiwi_controller

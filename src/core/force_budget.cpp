#include "kiwi_controller/core/force_budget.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {

// Loads are affine in the drive forces: F_load = c0 + Q F_drive with Q = L D⁻¹ (the CoG
// acceleration is D⁻¹ F_drive whatever the twist). Over the box lo ≤ F ≤ hi the smallest
// load of wheel i is c0_i + Σ_j min(Q_ij lo_j, Q_ij hi_j). The box grows from the hull
// [min(0, F_plan), max(0, F_plan)] by t·w_j on both sides (w_j = μ' · planned load); the
// conditions |F_i| ≤ μ' F_load,i are affine in the forces, so the box's corners are the
// worst case, and at each end of each wheel's interval the worst corner's condition is
// linear in t: the largest t is a minimum of ratios, in closed form.
void wheelForceBudget(const RobotModel& model, const Twist& twist, const Twist& twist_rate,
                      double clamp_friction, WheelForceBudget& out) {
  const int n = model.wheel_count;
  const Eigen::Vector3d cog_accel = cogAcceleration(model, twist, twist_rate);
  Eigen::Vector3d drive_N, load_N;
  wheelForces(model, cog_accel, drive_N, load_N);
  out.planned_force_N = drive_N.head(n);
  out.planned_load_N = load_N.head(n);
  out.min_force_N.resize(n);
  out.max_force_N.resize(n);

  const Eigen::Matrix3d& q = model.load_per_drive_force;
  const double mu = std::max(0.0, clamp_friction);
  Eigen::Vector3d lo, hi, width;
  for (int i = 0; i < n; ++i) {
    lo(i) = std::min(0.0, drive_N(i));
    hi(i) = std::max(0.0, drive_N(i));
    // A wheel the plan nearly unloads still gets a width: a tenth of its static share.
    width(i) = mu * std::max(load_N(i), 0.1 * model.static_load_N(i));
  }
  double t = 1.0;  // a full μ'·load each way can never be safe for every combination
  bool guaranteed = true;
  for (int i = 0; i < n; ++i) {
    // The other wheels at their load-lowering ends; wheel i's own force moves its load
    // too (Q_ii), so each end of its interval is its own condition.
    double others_min_load = model.static_load_N(i);
    double others_rate = 0.0;
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      others_min_load += std::min(q(i, j) * lo(j), q(i, j) * hi(j));
      others_rate += std::abs(q(i, j)) * width(j);
    }
    // F_i = hi_i:  hi_i (1 − μ' Q_ii) ≤ μ' · others;  F_i = lo_i:  −lo_i (1 + μ' Q_ii) ≤ μ' · others.
    const double gains[2] = {1.0 - mu * q(i, i), 1.0 + mu * q(i, i)};
    const double ends[2] = {hi(i), -lo(i)};
    for (int side = 0; side < 2; ++side) {
      const double slack = mu * others_min_load - gains[side] * ends[side];
      const double rate = gains[side] * width(i) + mu * others_rate;
      if (slack < 0.0) guaranteed = false;
      if (rate > 0.0) t = std::min(t, slack / rate);
    }
  }
  if (!guaranteed || !(t > 0.0)) t = 0.0;  // also NaN
  out.headroom_fraction = t;
  out.guaranteed = guaranteed;
  for (int i = 0; i < n; ++i) {
    out.min_force_N(i) = lo(i) - t * width(i);
    out.max_force_N(i) = hi(i) + t * width(i);
  }
}

}  // namespace kiwi_controller

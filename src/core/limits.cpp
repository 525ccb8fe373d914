#include "kiwi_controller/core/limits.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {

void buildVelocitySpace(const RobotModel& model, HalfSpaceSet& out) {
  out.clear();
  for (int i = 0; i < model.wheel_count; ++i) {
    const Eigen::Vector3d row = model.inverse_jacobian.row(i).transpose();
    const double limit = model.rim_speed_limit_mps(i);
    out.add(row, limit, ConstraintKind::kRimSpeed, i);
    out.add(-row, limit, ConstraintKind::kRimSpeed, i);
  }
}

AccelerationRows buildAccelerationSpace(const RobotModel& model, const Twist& twist, double friction,
                                        const AccelerationSets& sets, HalfSpaceSet& out) {
  out.clear();
  AccelerationRows rows;
  // a_cog = K · rate + k0 (cogAcceleration is affine in the rate).
  const double cx = model.params.cog_m.x();
  const double cy = model.params.cog_m.y();
  Eigen::Matrix3d rate_to_cog = Eigen::Matrix3d::Identity();
  rate_to_cog(0, 2) = -cy;
  rate_to_cog(1, 2) = cx;
  const Eigen::Vector3d cog_at_zero_rate = cogAcceleration(model, twist, Twist::Zero());

  const int n = model.wheel_count;
  // Per wheel: drive = Dk·rate + d0, load = Lk·rate + l0.
  const Eigen::Matrix3d drive_per_rate = model.drive_force_per_cog_accel * rate_to_cog;
  const Eigen::Matrix3d load_per_rate = model.load_per_cog_accel * rate_to_cog;
  const Eigen::Vector3d drive0 = model.drive_force_per_cog_accel * cog_at_zero_rate;
  const Eigen::Vector3d load0 = model.static_load_N + model.load_per_cog_accel * cog_at_zero_rate;

  rows.slip_begin = out.size;
  if (sets.slip) {
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d dk = drive_per_rate.row(i).transpose();
      const Eigen::Vector3d lk = load_per_rate.row(i).transpose();
      // ±(dk·a + d0) ≤ μ (lk·a + l0)
      out.add(dk - friction * lk, friction * load0(i) - drive0(i), ConstraintKind::kSlipForward, i);
      out.add(-dk - friction * lk, friction * load0(i) + drive0(i), ConstraintKind::kSlipBackward, i);
    }
  }
  rows.slip_end = rows.tip_begin = out.size;
  if (sets.tip_over) {
    for (int i = 0; i < n; ++i) {
      // lk·a + l0 ≥ 0
      out.add(-load_per_rate.row(i).transpose(), load0(i), ConstraintKind::kTipOver, i);
    }
  }
  rows.tip_end = rows.torque_begin = out.size;
  if (sets.torque) {
    WheelVector rim_speeds;
    inverseKinematics(model, twist, rim_speeds);
    for (int i = 0; i < n; ++i) {
      double min_force = 0.0, max_force = 0.0;
      motorForceRange(model, i, rim_speeds(i), min_force, max_force);
      const Eigen::Vector3d dk = drive_per_rate.row(i).transpose();
      out.add(dk, max_force - drive0(i), ConstraintKind::kTorqueDrive, i);
      out.add(-dk, drive0(i) - min_force, ConstraintKind::kTorqueBrake, i);
    }
  }
  rows.torque_end = out.size;
  return rows;
}

namespace {

// First s > 0 at which α + γ s + β s² turns negative (α ≥ 0); kUnbounded if never.
double firstNegativeRoot(double alpha, double gamma, double beta) {
  if (alpha < 0.0) return 0.0;
  if (beta == 0.0) return gamma < 0.0 ? -alpha / gamma : kUnbounded;
  const double discriminant = gamma * gamma - 4.0 * alpha * beta;
  if (discriminant < 0.0) return kUnbounded;  // β > 0 and no real root: always positive
  // Numerically stable roots: q = −(γ + sign(γ)√D)/2, roots q/β and α/q.
  const double q = -0.5 * (gamma + std::copysign(std::sqrt(discriminant), gamma));
  double r1 = q / beta, r2 = q != 0.0 ? alpha / q : kUnbounded;
  if (r1 > r2) std::swap(r1, r2);
  // The polynomial leaves α ≥ 0 at the first positive root where it decreases.
  for (const double r : {r1, r2})
    if (r > 0.0 && gamma + 2.0 * beta * r <= 0.0) return r;
  if (alpha == 0.0 && gamma < 0.0) return 0.0;
  return kUnbounded;
}

}  // namespace

double turningReserve(const RobotModel& model, const Twist& twist, double friction, ConstraintTag* binding) {
  const Eigen::Vector3d holding_accel = cogAcceleration(model, twist, Twist::Zero());  // homogeneous, degree 2
  const Eigen::Vector3d drive = model.drive_force_per_cog_accel * holding_accel;
  const Eigen::Vector3d load = model.load_per_cog_accel * holding_accel;
  WheelVector rim_speeds;
  inverseKinematics(model, twist, rim_speeds);
  const MotorParams& motor = model.params.motor;
  const double k_phi = motor.speed_constant_Vs_per_rad;
  double best = kUnbounded;
  ConstraintTag best_tag;
  auto consider = [&](double alpha, double gamma, double beta, ConstraintKind kind, int wheel) {
    const double s = firstNegativeRoot(alpha, gamma, beta);
    if (s < best) {
      best = s;
      best_tag = ConstraintTag{kind, static_cast<std::int8_t>(wheel)};
    }
  };
  for (int i = 0; i < 3; ++i) {
    const double c0 = model.static_load_N(i);
    consider(friction * c0, 0.0, friction * load(i) - drive(i), ConstraintKind::kSlipForward, i);
    consider(friction * c0, 0.0, friction * load(i) + drive(i), ConstraintKind::kSlipBackward, i);
    consider(c0, 0.0, load(i), ConstraintKind::kTipOver, i);
    // Motor: F_max(v) = A − B v, F_min(v) = −A − B v (eq. 44), v = s·v_i; current cap C.
    const double force_per_torque = model.force_per_motor_torque(i);
    const double shaft_per_rim = motor.gear_ratio / model.params.wheels[i].radius_m;
    const double a = motor.voltage_V * k_phi / motor.armature_resistance_ohm * force_per_torque;
    const double b = k_phi * k_phi * shaft_per_rim / motor.armature_resistance_ohm * force_per_torque;
    consider(a, -b * rim_speeds(i), -drive(i), ConstraintKind::kTorqueDrive, i);
    consider(a, b * rim_speeds(i), drive(i), ConstraintKind::kTorqueBrake, i);
    if (motor.current_limit_A > 0.0) {
      const double c = k_phi * motor.current_limit_A * force_per_torque;
      consider(c, 0.0, -drive(i), ConstraintKind::kTorqueDrive, i);
      consider(c, 0.0, drive(i), ConstraintKind::kTorqueBrake, i);
    }
  }
  if (binding) *binding = best_tag;
  return best;
}

double thesisFrictionReserve(const RobotModel& model, const Twist& twist_rate, double friction) {
  Eigen::Vector3d drive, load;
  wheelForces(model, twist_rate, drive, load);
  double reserve = kUnbounded;
  for (int i = 0; i < 3; ++i) {
    if (load(i) <= 0.0) return 0.0;
    const double required = std::abs(drive(i)) / load(i);
    if (required > 0.0) reserve = std::min(reserve, friction / required);
  }
  return reserve;
}

}  // namespace kiwi_controller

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

// The constant part of every limit, computed once from RobotParams (Pinocchio-style:
// a constant model, a preallocated workspace, free functions over both).
#pragma once

#include "kiwi_controller/core/robot_params.hpp"

#include <Eigen/Core>

#include <string>

namespace kiwi_controller {

/// Rim speeds of up to kMaxWheels wheels; never allocates.
using WheelVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWheels, 1>;
using WheelJacobian = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor, kMaxWheels, 3>;
using ForwardJacobian = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxWheels>;

/// Body twist (v_x [m/s], v_y [m/s], ω [rad/s]) of base_link in base_link, or its rate of
/// change (v̇_x, v̇_y [m/s²], ξ [rad/s²]).
using Twist = Eigen::Vector3d;

struct RobotModel {
  RobotParams params;
  int wheel_count = 0;
  double base_radius_m = 0.0;           ///< mean distance of the contacts from the centre

  /// Inverse kinematics, v_drive = J q̇; row i = (e_i, p_i × e_i) (thesis eqs. 1–2).
  WheelJacobian inverse_jacobian;
  /// Forward kinematics: J⁻¹ for three wheels, the least-squares pseudo-inverse for more.
  ForwardJacobian forward_jacobian;
  /// Per-wheel rim-speed limit: the rated speed or the motor's no-load speed, the smaller.
  WheelVector rim_speed_limit_mps;

  /// Dynamics exist for exactly three wheels (six unknowns, six equations).
  bool has_dynamics = false;
  /// F_drive = D · (a_cog,x, a_cog,y, ξ) [N per m/s², N per rad/s²].
  Eigen::Matrix3d drive_force_per_cog_accel = Eigen::Matrix3d::Zero();
  /// F_load = c0 + L · (a_cog,x, a_cog,y, ξ); the ξ column is zero (loads ignore ξ).
  Eigen::Vector3d static_load_N = Eigen::Vector3d::Zero();
  Eigen::Matrix3d load_per_cog_accel = Eigen::Matrix3d::Zero();
  /// F_load = c0 + Q · F_drive, Q = L · D⁻¹: the loads follow from the drive forces alone.
  Eigen::Matrix3d load_per_drive_force = Eigen::Matrix3d::Zero();
  /// Wheel rim force per motor torque: gear / r_w [1/m].
  WheelVector force_per_motor_torque;
};

struct RobotModelResult {
  RobotModel model;
  std::string error;  ///< empty on success
  bool ok() const { return error.empty(); }
};

/// Validates the parameters and precomputes the model.
RobotModelResult buildRobotModel(const RobotParams& params);

// ---- Kinematics (§4.1) ----------------------------------------------------------------

/// Rim speeds v_drive = J q̇ [m/s].
inline void inverseKinematics(const RobotModel& model, const Twist& twist, WheelVector& rim_speeds) {
  rim_speeds.noalias() = model.inverse_jacobian * twist;
}

/// Body twist from rim speeds: exact for three wheels, least squares for more.
inline Twist forwardKinematics(const RobotModel& model, const WheelVector& rim_speeds) {
  return model.forward_jacobian * rim_speeds;
}

// ---- Dynamics (§4.4, extended) --------------------------------------------------------

/// Inertial acceleration of the CoG in body coordinates, with the angular-acceleration
/// component kept: (a_cog,x, a_cog,y, ξ). `twist` is the current body twist and
/// `twist_rate` its rate of change; c the CoG offset:
///   a_cog = v̇ + ω ẑ × v + ξ ẑ × c − ω² c.
/// The thesis uses a_cog = v̇ (no turning terms, CoG at the centre).
inline Eigen::Vector3d cogAcceleration(const RobotModel& model, const Twist& twist,
                                       const Twist& twist_rate) {
  const double cx = model.params.cog_m.x();
  const double cy = model.params.cog_m.y();
  const double w = twist.z();
  const double xi = twist_rate.z();
  return {twist_rate.x() - w * twist.y() - xi * cy - w * w * cx,
          twist_rate.y() + w * twist.x() + xi * cx - w * w * cy, xi};
}

/// Drive and load force of each wheel [N] for a CoG acceleration (a_x, a_y, ξ).
inline void wheelForces(const RobotModel& model, const Eigen::Vector3d& cog_accel,
                        Eigen::Vector3d& drive_N, Eigen::Vector3d& load_N) {
  drive_N.noalias() = model.drive_force_per_cog_accel * cog_accel;
  load_N = model.static_load_N;
  load_N.noalias() += model.load_per_cog_accel * cog_accel;
}

/// Motor force limits at a rim speed: the two ends of the torque–speed line (eq. 41,
/// Ω = gear·v/r_w), clipped by the current limit when set; returned as rim forces [N].
void motorForceRange(const RobotModel& model, int wheel, double rim_speed_mps,
                     double& min_force_N, double& max_force_N);

}  // namespace kiwi_controller

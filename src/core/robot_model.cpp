#include "kiwi_controller/core/robot_model.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace kiwi_controller {

RobotModelResult buildRobotModel(const RobotParams& params) {
  RobotModelResult result;
  result.error = validate(params);
  if (!result.ok()) return result;

  RobotModel& m = result.model;
  m.params = params;
  const int n = static_cast<int>(params.wheels.size());
  m.wheel_count = n;
  m.inverse_jacobian.resize(n, 3);
  m.rim_speed_limit_mps.resize(n);
  m.force_per_motor_torque.resize(n);
  m.base_radius_m = 0.0;
  const MotorParams& motor = params.motor;
  for (int i = 0; i < n; ++i) {
    const WheelParams& w = params.wheels[i];
    const Eigen::Vector2d& p = w.contact_m;
    const Eigen::Vector2d& e = w.drive_direction;
    // v_drive,i = e_i · (v + ω ẑ × p_i)  (eqs. 1–2)
    m.inverse_jacobian.row(i) << e.x(), e.y(), p.x() * e.y() - p.y() * e.x();
    const double no_load_rim_speed =
        w.radius_m * motor.voltage_V / (motor.speed_constant_Vs_per_rad * motor.gear_ratio);
    m.rim_speed_limit_mps(i) = std::min(w.max_rim_speed_mps, no_load_rim_speed);
    m.force_per_motor_torque(i) = motor.gear_ratio / w.radius_m;
    m.base_radius_m += p.norm() / n;
  }
  const Eigen::Matrix<double, Eigen::Dynamic, 3> jacobian = m.inverse_jacobian;
  const Eigen::Matrix<double, 3, Eigen::Dynamic> pinv =
      (jacobian.transpose() * jacobian).inverse() * jacobian.transpose();
  m.forward_jacobian = pinv;

  m.has_dynamics = (n == 3);
  if (!m.has_dynamics) return result;

  // Six unknowns (drive and load of each wheel), six equations (§4.4, derived here):
  //   Σ F_drive,i e_i = m a_cog                      (horizontal force)
  //   Σ F_drive,i (d_i × e_i) = I_z ξ                (torque about the CoG, z)
  //   Σ F_load,i = m g                               (vertical force)
  //   Σ d_i,x F_load,i = −h m a_x,  Σ d_i,y F_load,i = −h m a_y   (torque about x, y)
  // with d_i = p_i − c. The horizontal block gives the drive forces alone; the loads
  // follow from the vertical block and do not depend on ξ.
  const Eigen::Vector2d c = params.cog_m.head<2>();
  const double h = params.cog_m.z();
  const double mass = params.mass_kg;
  Eigen::Matrix3d wrench_per_drive;  // columns: wrench (F_x, F_y, τ_z about CoG) of 1 N at wheel i
  Eigen::Matrix3d load_balance;      // rows: Σ F_load, Σ d_x F_load, Σ d_y F_load
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d d = params.wheels[i].contact_m - c;
    const Eigen::Vector2d& e = params.wheels[i].drive_direction;
    wrench_per_drive.col(i) << e.x(), e.y(), d.x() * e.y() - d.y() * e.x();
    load_balance.col(i) << 1.0, d.x(), d.y();
  }
  const Eigen::Matrix3d drive_inverse = wrench_per_drive.inverse();
  const Eigen::Matrix3d load_inverse = load_balance.inverse();
  m.drive_force_per_cog_accel =
      drive_inverse * Eigen::Vector3d(mass, mass, params.inertia_z_kgm2).asDiagonal();
  m.static_load_N = load_inverse * Eigen::Vector3d(mass * params.gravity_mps2, 0.0, 0.0);
  Eigen::Matrix3d load_rhs = Eigen::Matrix3d::Zero();
  load_rhs(1, 0) = -h * mass;
  load_rhs(2, 1) = -h * mass;
  m.load_per_cog_accel = load_inverse * load_rhs;
  m.load_per_drive_force = m.load_per_cog_accel * m.drive_force_per_cog_accel.inverse();
  return result;
}

void motorForceRange(const RobotModel& model, int wheel, double rim_speed_mps, double& min_force_N,
                     double& max_force_N) {
  const MotorParams& motor = model.params.motor;
  const double k_phi = motor.speed_constant_Vs_per_rad;
  const double shaft_speed = motor.gear_ratio * rim_speed_mps / model.params.wheels[wheel].radius_m;
  const double back_emf = k_phi * shaft_speed;
  double max_torque = (motor.voltage_V - back_emf) * k_phi / motor.armature_resistance_ohm;
  double min_torque = (-motor.voltage_V - back_emf) * k_phi / motor.armature_resistance_ohm;
  if (motor.current_limit_A > 0.0) {
    const double current_torque = k_phi * motor.current_limit_A;
    max_torque = std::min(max_torque, current_torque);
    min_torque = std::max(min_torque, -current_torque);
  }
  max_force_N = max_torque * model.force_per_motor_torque(wheel);
  min_force_N = min_torque * model.force_per_motor_torque(wheel);
}

}  // namespace kiwi_controller

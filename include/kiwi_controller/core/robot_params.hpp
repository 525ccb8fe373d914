// Robot description: plain data, SI units, in base_link (REP-103: x forward, y left, z up),
// origin at the geometric centre on the floor (thesis Fig. 10).
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

namespace kiwi_controller {

/// Largest number of wheels the preallocated workspaces hold.
constexpr int kMaxWheels = 8;

struct WheelParams {
  Eigen::Vector2d contact_m{0.0, 0.0};   ///< contact point p_i from the geometric centre [m]
  Eigen::Vector2d drive_direction{1.0, 0.0};  ///< unit drive direction e_i in the floor plane
  double radius_m = 0.0;                 ///< rolling radius r_w [m]
  double max_rim_speed_mps = 0.0;        ///< rated rim speed [m/s]
};

/// Brushed DC motor driving each wheel through a gear (thesis eq. 41).
struct MotorParams {
  double voltage_V = 0.0;                 ///< V_a,max, largest armature voltage [V]
  double speed_constant_Vs_per_rad = 0.0; ///< kφ [V s/rad] = [N m/A]
  double armature_resistance_ohm = 0.0;   ///< R_a [Ω]
  double gear_ratio = 1.0;                ///< motor revolutions per wheel revolution
  double current_limit_A = 0.0;           ///< amplifier current limit [A]; 0 = none
  /// The amplifiers' rated torque (CiA 402 0x6076) [N m], the unit of their torque offset
  /// and limits; 0 = kφ · current_limit (kφ · V/R, the stall torque, when that is 0 too).
  double rated_torque_Nm = 0.0;
};

/// The rated torque the amplifiers and the node agree on (see MotorParams::rated_torque_Nm).
double ratedMotorTorque_Nm(const MotorParams& motor);

struct RobotParams {
  std::vector<WheelParams> wheels;
  double mass_kg = 0.0;
  double inertia_z_kgm2 = 0.0;            ///< about the vertical axis through the CoG
  Eigen::Vector3d cog_m{0.0, 0.0, 0.0};   ///< (c_x, c_y) from the centre, z = height h [m]
  double friction_coefficient = 0.0;      ///< measured Coulomb μ
  double friction_safety = 1.0;           ///< fraction of μ the limiter may use (§5.5.4)
  double gravity_mps2 = 9.81;
  MotorParams motor;

  double usableFriction() const { return friction_coefficient * friction_safety; }
};

/// Regular kiwi layout: three wheels 120° apart at `base_radius_m`, wheel 1 at
/// `first_wheel_angle_deg` from +x, each driving along the clockwise tangent (thesis Fig. 16).
std::vector<WheelParams> kiwiLayout(double base_radius_m, double first_wheel_angle_deg,
                                    double wheel_radius_m, double max_rim_speed_mps);

/// Empty when the parameters describe a physical robot, otherwise one line naming the
/// first bad field and why, e.g. "robot.mass: must be > 0 (got -1)".
std::string validate(const RobotParams& params);

}  // namespace kiwi_controller

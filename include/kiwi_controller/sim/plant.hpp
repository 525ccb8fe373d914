// Rigid-body plant of a three-wheel omni robot on a flat floor, with per-wheel Coulomb
// friction (one true μ per wheel, setWheelFriction), load transfer (CoG height and offset)
// and wheel spin inertia. ROS-free.
//
// Frames: pose (x, y, θ) of base_link in odom; twist (v_x, v_y, ω) of base_link in
// base_link (REP-103). Wheel i: contact p_i, drive direction e_i, radius r (RobotModel).
// A positive wheel speed drives the rim along +e_i (rim speed r·ω_i = J_i·twist when
// the wheel sticks). Rollers are ideal: no force along the free direction.
//
// Time stepping (velocity level, one linear 6×6 solve per step with an active set):
// unknowns are the CoG velocity u⁺ (body frame at the end of the step), ω⁺ and the drive
// forces F_i the floor exerts on the robot along e_i:
//   m (u⁺ − Rot(−ω dt) u) = dt Σ F_i e_i        (Newton; the frame rotation carries the
//                                                 turning terms ω ẑ × v and −ω² c)
//   I_z (ω⁺ − ω)          = dt Σ (d_i × e_i) F_i  (about the CoG, d_i = p_i − c)
//   sticking wheel:  J_w ω_i⁺ = J_w ω_i + dt (τ_i − r F_i),  r ω_i⁺ = J_i · twist⁺
//   slipping wheel:  F_i = μ_i N_i sgn(s_i),  s_i = r ω_i − J_i · twist (slip speed)
// The loads N_i follow from the vertical force and the roll/pitch moment balance about
// the CoG (the same six-equation balance as the core, thesis §4.4, derived here again
// from the contact forces): Σ N = m g, Σ d_i,x N_i = −h Σ F_i e_i,x, Σ d_i,y N_i = −h Σ F_i e_i,y.
// The constraint impulses are the mass-metric projection onto the rolling constraints,
// so a coast never gains energy, and with massless wheels momentum is conserved exactly.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"

#include <Eigen/Core>

#include <array>
#include <string>

namespace kiwi_controller {
namespace sim {

constexpr int kSimWheels = 3;

enum class WheelContact : unsigned char {
  kSticking,  ///< rolls without slip: r ω_i = J_i · twist
  kSlipping,  ///< kinetic friction μ N_i opposing the slip
  kLifted     ///< load ≤ 0: no contact force (tip-over)
};

struct PlantState {
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();   ///< x, y [m], θ [rad] in odom
  Twist twist = Twist::Zero();                      ///< body twist of base_link
  Eigen::Vector3d wheel_speed_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d wheel_angle_rad = Eigen::Vector3d::Zero();
  std::array<WheelContact, kSimWheels> contact{
      {WheelContact::kSticking, WheelContact::kSticking, WheelContact::kSticking}};
};

/// What the last step needed from the floor.
struct ContactReport {
  Eigen::Vector3d drive_force_N = Eigen::Vector3d::Zero();  ///< F_i along e_i, on the robot
  Eigen::Vector3d load_N = Eigen::Vector3d::Zero();         ///< N_i (negative = would lift)
  Eigen::Vector3d slip_speed_mps = Eigen::Vector3d::Zero(); ///< r ω_i − J_i·twist, end of step
  std::array<bool, kSimWheels> slipping{{false, false, false}};
  /// Inertial CoG acceleration (a_x, a_y [m/s²] in base_link, ξ [rad/s²]) over the step;
  /// the argument of the core's wheelForces().
  Eigen::Vector3d cog_acceleration = Eigen::Vector3d::Zero();
  /// The true μ each wheel had in the step (setWheelFriction; the robot YAML's by default).
  Eigen::Vector3d friction_coefficient = Eigen::Vector3d::Zero();
  int active_set_iterations = 0;
};

struct PlantParams {
  /// Spin inertia of one wheel about its axle, rotor reflected through the gear
  /// included (J_wheel + gear² J_rotor) [kg m²]. 0 = massless wheels.
  double wheel_inertia_kgm2 = 1.5e-3;
};

class RigidBodyPlant {
 public:
  /// `model` must have dynamics (three wheels); the plant uses its geometry, mass,
  /// inertia, CoG and the TRUE friction coefficient (not friction_safety).
  RigidBodyPlant(const RobotModel& model, const PlantParams& params);

  /// Advances by dt_s with the given wheel-axle torques [N m] (positive drives along e_i).
  void step(double dt_s, const Eigen::Vector3d& wheel_torque_Nm);

  const PlantState& state() const { return state_; }
  /// Sets the state; sticking wheels are put on their rolling constraint.
  void setState(const PlantState& state);
  const ContactReport& contacts() const { return report_; }
  const RobotModel& model() const { return model_; }
  const PlantParams& params() const { return params_; }

  /// Latched on the first step in which a load reached zero.
  bool tippedOver() const { return tipped_over_; }
  int tipWheel() const { return tip_wheel_; }
  const Eigen::Vector3d& tipCogAcceleration() const { return tip_cog_acceleration_; }

  /// Changes the body's mass, CoG (base_link: x, y from the geometric centre, z above the
  /// floor) and I_z about the CoG between two steps, as a moving arm or a payload does. The
  /// twist of base_link and the wheel speeds are kept (the arm's own reaction forces are not
  /// modelled: the mass distribution is quasi-static). No allocation when valid; otherwise a
  /// one-line reason and nothing changes.
  std::string setMassProperties(double mass_kg, const Eigen::Vector3d& cog_m, double inertia_z_kgm2);
  /// Sets each wheel's true friction coefficient for the following steps (a floor whose μ
  /// varies: FrictionMap); until called, every wheel has the model's μ. No allocation; a
  /// value that is not finite and > 0 is refused with a one-line reason, nothing changes.
  std::string setWheelFriction(const Eigen::Vector3d& mu);
  const Eigen::Vector3d& wheelFriction() const { return wheel_mu_; }

  /// The wheel loads N_i at rest [N] for the present mass properties.
  Eigen::Vector3d staticLoads_N() const;

  /// Kinetic energy of body and wheel spin [J].
  double kineticEnergy() const;
  /// m·V_cog in odom [kg m/s].
  Eigen::Vector2d linearMomentum() const;
  /// About the odom origin, z [kg m²/s] (body only; wheel spin axes are horizontal).
  double angularMomentum() const;
  /// CoG velocity in base_link [m/s].
  Eigen::Vector2d cogVelocity() const;

 private:
  RobotModel model_;
  PlantParams params_;
  PlantState state_;
  ContactReport report_;
  Eigen::Vector3d wheel_mu_;  // the true μ per wheel
  bool tipped_over_ = false;
  int tip_wheel_ = -1;
  Eigen::Vector3d tip_cog_acceleration_ = Eigen::Vector3d::Zero();

  void updateLoadGeometry();

  // Geometry of the loads; changes with the mass properties.
  std::array<Eigen::Vector2d, kSimWheels> e_;
  std::array<double, kSimWheels> k_;  // (d_i × e_i)_z
  Eigen::Vector3d load_static_N_;     // loads at rest
  Eigen::Vector3d load_per_force_x_;  // ∂N/∂(Σ F e)_x [1]
  Eigen::Vector3d load_per_force_y_;
};

}  // namespace sim
}  // namespace kiwi_controller

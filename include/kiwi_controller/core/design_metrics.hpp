// Scalar figures of a robot for design (§4.9, §5.2): Ψ of the phase spaces, braking
// distance, climbing angle, and the Thesis 1 circular-path numbers.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"

namespace kiwi_controller {

/// The factor s by which the angular axis (rad/s or rad/s²) is multiplied before Ψ is
/// measured, so the axis has the units of the linear ones. The thesis's normalisation
/// (§4.9.3): choose s so that the reference space is as close to a cube as it can be
/// (the largest Ψ over s). For a regular kiwi with the CoG at the centre the reference
/// space is then exactly a cube: s = √2·r for velocity, s = I_z/(√2·m·r) for the h = 0
/// slip space.
double velocityAngularScale(const RobotModel& model);
double accelerationAngularScale(const RobotModel& model);

struct ExtremeAcceleration {
  double min_mps2 = 0.0;        ///< shortest boundary vector of the ξ = 0 section
  double min_direction_deg = 0.0;
  double max_mps2 = 0.0;        ///< longest
  double max_direction_deg = 0.0;
};

struct DesignReport {
  double psi_velocity = 0.0;
  double psi_acceleration_slip = 0.0;
  double velocity_angular_scale_m = 0.0;
  double acceleration_angular_scale_m = 0.0;
  double velocity_volume = 0.0;          ///< in scaled coordinates
  double velocity_area = 0.0;
  double slip_volume = 0.0;
  double slip_area = 0.0;
  ExtremeAcceleration accel;             ///< ξ = 0 section of slip ∩ tip ∩ torque at rest
  double braking_distance_m = 0.0;       ///< eq. (56) at v0
  double climb_angle_deg = 0.0;          ///< eq. (57)
  double circular_path_marginal_distance_m = 0.0;  ///< eq. (21): 8 r sin(α/2)
  double travel_time_ratio_1m = 0.0;     ///< circular vs straight for 1 m (eq. 24); 0 if > 8r
};

/// Requires model.has_dynamics. `initial_speed_mps` is v0 of eq. (56).
DesignReport designReport(const RobotModel& model, double initial_speed_mps);

/// Ψ of the wheel-slip acceleration space at rest (the Ψ_f of Thesis 3), in the
/// normalisation of accelerationAngularScale.
double slipSphericity(const RobotModel& model, double angular_scale);

/// ξ = 0 section extremes of the acceleration space at rest.
ExtremeAcceleration extremeAccelerations(const RobotModel& model);

// ---- Thesis 1 (§4.3.1) ---------------------------------------------------------------

/// Non-zero root of 4 sin(α/2) = √3 α (eq. 19): α ≈ 1.8312 rad.
double thesis1MarginalAngle();
/// Distance below which the circular path (R = 4r) is faster: 8 r sin(α/2) ≈ 6.343 r.
double thesis1MarginalDistance(double base_radius_m);
/// Time along the R = 4r arc (at 4/3 v_max) over time along the straight line (at
/// 2√3/3 v_max) for a goal `distance_m` away; 0 when the distance exceeds 8r.
double thesis1TravelTimeRatio(double base_radius_m, double distance_m);

}  // namespace kiwi_controller

// The phase spaces of §4 as half-space sets, and the reserve multipliers λ, σ_f, σ_t,
// σ_tip computed exactly (the largest scale of the request that stays inside each set).
#pragma once

#include "kiwi_controller/core/halfspaces.hpp"
#include "kiwi_controller/core/robot_model.hpp"

namespace kiwi_controller {

/// Velocity space φ_v (eq. 7): ±J_i q̇ ≤ v_max,i, two rows per wheel. Constant.
void buildVelocitySpace(const RobotModel& model, HalfSpaceSet& out);

/// Which acceleration limits to include.
struct AccelerationSets {
  bool slip = true;
  bool tip_over = true;
  bool torque = true;
};

/// Row ranges of an acceleration set built by buildAccelerationSpace (n = wheel count):
/// slip [0, 2n), tip-over [2n, 3n), torque [3n, 5n) — each only when included.
struct AccelerationRows {
  int slip_begin = 0, slip_end = 0;
  int tip_begin = 0, tip_end = 0;
  int torque_begin = 0, torque_end = 0;
};

/// Acceleration space φ_a at the body twist `twist`, in twist-rate coordinates
/// (v̇_x, v̇_y, ξ). The inertial terms of cogAcceleration shift the half-spaces: when the
/// body turns, the zero twist rate may lie outside. `friction` is the μ to use (usually
/// params.usableFriction()). Requires model.has_dynamics.
AccelerationRows buildAccelerationSpace(const RobotModel& model, const Twist& twist,
                                        double friction, const AccelerationSets& sets,
                                        HalfSpaceSet& out);

/// Turning reserve (beyond the thesis): the largest s such that every twist s'·twist with
/// s' ≤ s can be held — its zero twist rate lies inside φ_a (slip, tip-over and torque).
/// A twist that turns (ω ≠ 0 with v ≠ 0, or a CoG offset) needs a CoG acceleration
/// ω ẑ × v − ω² c just to keep going; it is quadratic in the twist's scale, so each limit
/// is a quadratic α + γ s + β s² ≥ 0 and s is the first root, in closed form.
/// `binding` (optional) receives the limit that ends it.
double turningReserve(const RobotModel& model, const Twist& twist, double friction,
                      ConstraintTag* binding = nullptr);

struct Reserves {
  double lambda = kUnbounded;        ///< velocity reserve (eq. 4), exact
  double lambda_turn = kUnbounded;   ///< turning reserve of the request (turningReserve)
  double sigma_slip = kUnbounded;    ///< friction reserve σ_f, exact (with load transfer)
  double sigma_torque = kUnbounded;  ///< motor-torque reserve σ_t at the current speeds
  double sigma_tip = kUnbounded;     ///< tip-over reserve
  double sigma = kUnbounded;         ///< min(σ_f, σ_t, σ_tip)
  double sigma_slip_thesis = kUnbounded;  ///< eq. (39): min μ/μ_required, for comparison
  ConstraintTag velocity_binding;     ///< the row that bounds λ
  ConstraintTag turning_binding;      ///< the limit that bounds λ_turn
  ConstraintTag acceleration_binding; ///< the row that bounds σ
  bool zero_accel_feasible = true;    ///< the twist rate 0 lies inside φ_a
};

/// Thesis eq. (39), as printed: min over wheels of μ / (|F_drive| / F_load), with
/// a_cog = twist_rate (no turning terms). 0 when a wheel would lift off.
double thesisFrictionReserve(const RobotModel& model, const Twist& twist_rate, double friction);

}  // namespace kiwi_controller

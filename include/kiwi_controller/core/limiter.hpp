// The limiter step of thesis Fig. 43, exact: requested twist, measured twist, dt →
// limited twist rate and twist, wheel references, and the reserves that bound them.
#pragma once

#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/robot_model.hpp"

namespace kiwi_controller {

struct LimiterInput {
  Twist requested_twist = Twist::Zero();  ///< cmd_vel [m/s, m/s, rad/s]
  Twist measured_twist = Twist::Zero();   ///< from wheel feedback (or the last output)
  double dt_s = 0.01;                      ///< control period [s]
  /// Further limits on this step's twist rate, n·ν̇ ≤ b in rate coordinates, owned by the
  /// caller (nullptr or empty: none). The drive controller's fault stop puts a faulted wheel
  /// here: an unpowered one makes no drive force (one in its fault reaction gets no row: it
  /// ramps on its own). Dropped (extra_relaxed) before any other limit.
  const HalfSpaceSet* extra_rows = nullptr;
};

struct LimiterOutput {
  Twist limited_twist = Twist::Zero();
  Twist requested_accel = Twist::Zero();  ///< (target − measured)/dt
  Twist limited_accel = Twist::Zero();
  WheelVector wheel_speeds_mps;           ///< rim-speed references J · limited_twist
  Reserves reserves;
  /// How the command was found: by scaling along the requested direction (the thesis's
  /// way), or — when the zero rate or the measured twist lies outside the sets — by
  /// projecting onto them (closest feasible rate).
  bool projected = false;
  bool torque_relaxed = false;    ///< no rate satisfies the motor limits; slip/tip kept
  bool velocity_relaxed = false;  ///< the measured twist is too far outside φ_v to return in one step
  bool extra_relaxed = false;     ///< no rate satisfies LimiterInput::extra_rows with the limits
};

/// Preallocated scratch space for limiterStep.
struct LimiterWorkspace {
  explicit LimiterWorkspace(const RobotModel& model);
  HalfSpaceSet velocity_space;   ///< constant, built once
  HalfSpaceSet acceleration_space;
  HalfSpaceSet combined;         ///< acceleration rows + velocity rows in rate coordinates
  AccelerationRows rows;
};

/// One control step. Order (a reordering of Fig. 43 that makes both limits exact):
///  1. the requested twist is scaled by min(1, λ, λ_turn) into φ_v and into the twists
///     that can be held while turning (turningReserve), keeping its direction;
///  2. the requested rate a = (target − measured)/dt is scaled by min(1, σ) into φ_a at the
///     measured twist (slip ∩ tip-over ∩ torque), keeping its direction; the new twist then
///     lies between two points of the convex φ_v, so it is inside φ_v too;
///  3. where 0 ∉ φ_a (cornering faster than friction allows) or the measured twist ∉ φ_v,
///     or the scaled rate misses the input's extra rows, the rate is the projection of a
///     onto φ_a ∩ (φ_v − measured)/dt ∩ extra rows; the extra rows are dropped first, then
///     the motor limits, before friction and tip-over, if nothing satisfies them all.
/// A stop (requested twist 0) asks for the whole twist to vanish in one period — the
/// largest deceleration there is — so it ends on the boundary of φ_a (the largest safe
/// deceleration, §5.4.1) unless the robot can stop within the period.
/// No allocation, no exception; finite inputs give finite outputs. Requires has_dynamics.
void limiterStep(const RobotModel& model, const LimiterInput& input, LimiterWorkspace& workspace,
                 LimiterOutput& output);

/// Closest point to `target` inside rows [0, set.size) of `set` in the metric
/// |diag(weights)·(x − target)|: a dual active-set method (Goldfarb–Idnani), exact, a few
/// rounds of O(rows) each. Returns false when the set is empty.
bool projectOntoPolytope(const HalfSpaceSet& set, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& weights, Eigen::Vector3d& out);
/// The same by enumerating every active set of up to three rows (O(rows^4)): the
/// reference for the tests, and the fallback for degenerate input.
bool projectOntoPolytopeByEnumeration(const HalfSpaceSet& set, const Eigen::Vector3d& target,
                                      const Eigen::Vector3d& weights, Eigen::Vector3d& out);

}  // namespace kiwi_controller

// The limits a local planner works inside, as half-space sets (ROS-free):
//  (a) the robot's phase spaces — velocity space φ_v (constant) and acceleration space φ_a
//      at the measured twist (slip, tip-over, torque), from the core or from the
//      kiwi_controller/Limits message;
//  (b) constant, direction-independent limits set to the worst direction (a prism
//      |v| ≤ V, |ω| ≤ W and |a| ≤ A, |ξ| ≤ Ξ that fits inside the phase spaces);
//  (c) the same shape set to the average over directions (what a constant-limit
//      configuration tuned on "typical" motion uses; it leaves the phase spaces).
// Twists are (v_x [m/s], v_y [m/s], ω [rad/s]) in base_link; rates (v̇_x, v̇_y [m/s²], ξ [rad/s²]).
#pragma once

#include "kiwi_controller/core/halfspaces.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/robot_model.hpp"

#include <Eigen/Core>

#include <string>

namespace kiwi_controller {
namespace planners {

/// Pose (x [m], y [m], θ [rad]) of base_link in odom.
using Pose2 = Eigen::Vector3d;

struct PlannerLimits {
  HalfSpaceSet velocity_space;      ///< twists n·q ≤ b
  HalfSpaceSet acceleration_space;  ///< twist rates n·a ≤ b at `measured_twist`
  Twist measured_twist = Twist::Zero();
};

enum class LimitMode { kPhaseSpace, kConstantWorst, kConstantAverage };
const char* limitModeName(LimitMode mode);
/// "phase", "worst", "average" → mode; false when unknown.
bool parseLimitMode(const std::string& text, LimitMode& mode);

/// Direction-independent limits: a disc of linear speed × an angular interval, and the
/// same for rates.
struct ConstantLimits {
  double linear_speed_mps = 0.0;
  double angular_speed_radps = 0.0;
  double linear_accel_mps2 = 0.0;
  double angular_accel_radps2 = 0.0;
};

/// Number of sides of the polygon that stands in for a disc (inscribed: conservative).
constexpr int kDiscSides = 16;

/// Writes the prism {|v| ≤ V, |ω| ≤ W} (or its rate counterpart) as kDiscSides + 2 rows.
void constantPrism(double linear_limit, double angular_limit, HalfSpaceSet& out);

/// Largest linear speed along direction `angle_rad` [rad, base_link] with angular speed
/// `omega` inside the set (n·(v cos a, v sin a, ω) ≤ b); 0 when (0, 0, ω) is outside.
double linearReserveAtAngular(const HalfSpaceSet& set, double angle_rad, double omega);

struct LimitsConfig {
  LimitMode mode = LimitMode::kPhaseSpace;
  /// Friction the limits use (usually params.usableFriction()).
  double friction = 0.0;
  AccelerationSets sets;
  /// Constant modes: the angular speed limit as a fraction of the pure-rotation speed
  /// reserve, and the angular rate limit as a fraction of the pure-rotation rate reserve at
  /// rest (the rest is left to linear motion; turning at speed needs friction for ω × v).
  double angular_speed_fraction = 0.06;
  double angular_accel_fraction = 0.2;
  /// Directions sampled for the worst / average.
  int direction_samples = 360;
};

/// Computes the limits of one mode. Phase-space mode rebuilds φ_a at each measured twist;
/// the constant modes compute their ConstantLimits once.
class LimitsProvider {
 public:
  LimitsProvider(const RobotModel& model, const LimitsConfig& config);
  void update(const Twist& measured_twist, PlannerLimits& out) const;
  const ConstantLimits& constantLimits() const { return constant_; }
  LimitMode mode() const { return config_.mode; }
  const RobotModel& model() const { return model_; }

 private:
  RobotModel model_;
  LimitsConfig config_;
  HalfSpaceSet velocity_space_;
  ConstantLimits constant_;
};

/// Pose after moving with the constant body twist for `dt_s` from `pose` (exact arc).
Pose2 integrateTwist(const Pose2& pose, const Twist& twist, double dt_s);

/// The rate (q1 − q0)/dt that takes the measured twist to a command lies inside the
/// slip space of friction `mu` at q0 (slip rows only; the simulator's friction law).
bool rateSlips(const RobotModel& model, const Twist& q0, const Twist& q1, double dt_s, double mu);

}  // namespace planners
}  // namespace kiwi_controller

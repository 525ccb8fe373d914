// The thesis's wheel-slip test (§5.5.1) repeated in the simulator, and its comparison with
// the core's acceleration space (Tables I–II).
//
// One trial, direction φ, trial linear acceleration a, plane angular acceleration ξ0:
// the package's CANopen master (master::CanMaster) on an in-process CAN bus enables the
// three simulated amplifiers and commands a trapezoidal body-twist profile (wheel
// references by inverse kinematics at every 1 ms SYNC): accelerate at (a cos φ, a sin φ, ξ0) for accel_time_s, decelerate at
// half of it for twice as long, hold zero. When the robot has settled, its ground-truth
// stop pose is compared with the reference pose (the same profile integrated exactly).
// An error above error_threshold_m means the wheels slipped. Bisection on a gives the
// threshold. The model threshold is castRay of the core's slip set (TRUE μ, at rest) in
// the plane ξ = ξ0 along φ.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/sim/sim_params.hpp"

#include <string>
#include <vector>

namespace kiwi_controller {
namespace sim {

struct SlipProtocol {
  double accel_time_s = 0.3;        ///< duration of the acceleration phase
  double settle_time_s = 0.6;       ///< hold at zero before the stop pose is taken
  double error_threshold_m = 0.003; ///< stop-pose error counted as slip (position + r·|Δθ|)
  double accel_min_mps2 = 0.1;      ///< bisection bracket
  double accel_max_mps2 = 4.0;
  int bisection_steps = 10;         ///< bracket / 2^steps resolution (3.8 mm/s² by default)
};

struct SlipTrialResult {
  double stop_error_m = 0.0;   ///< |Δposition| + base_radius·|Δθ|
  bool slipped = false;        ///< stop_error_m > threshold
  bool plant_reported_slip = false;  ///< the plant had a slipping wheel at some step
  bool tipped_over = false;
  bool enabled = false;        ///< the amplifiers reached Operation enabled
};

SlipTrialResult runSlipTrial(const RobotModel& model, const SimParams& sim, double direction_rad,
                             double linear_accel_mps2, double angular_accel_rad_s2,
                             const SlipProtocol& protocol);

/// Bisection on the trial acceleration; returns the midpoint of the last bracket.
double measureSlipThreshold(const RobotModel& model, const SimParams& sim, double direction_rad,
                            double angular_accel_rad_s2, const SlipProtocol& protocol);

/// Largest a with (a cos φ, a sin φ, ξ0) in the core's slip set at rest with the TRUE μ
/// (castRay on the set shifted into the plane ξ = ξ0); 0 if ξ0 alone is outside.
double modelSlipThreshold(const RobotModel& model, double direction_rad, double angular_accel_rad_s2);

struct SlipRow {
  double direction_deg = 0.0;
  double measured_mps2 = 0.0;
  double model_mps2 = 0.0;
};

/// Tables I–II: mean absolute deviation [m/s²] and relative [%] (|model − measured| /
/// measured), and the linear correlation with the measured thresholds, for the core's
/// model and for the direction-independent constant (the mean of the measured thresholds,
/// whose correlation is undefined: reported as NaN).
struct SlipStatistics {
  double core_mad_mps2 = 0.0, core_mad_percent = 0.0, core_correlation = 0.0;
  double constant_mps2 = 0.0;
  double constant_mad_mps2 = 0.0, constant_mad_percent = 0.0, constant_correlation = 0.0;
};
SlipStatistics slipStatistics(const std::vector<SlipRow>& rows);

/// Sim parameters for slip tests: the amplifier current limit raised to the motor's stall
/// current (V/R) so that friction, not torque, bounds the acceleration.
SimParams slipTestSimParams(const RobotModel& model, SimParams sim);

}  // namespace sim
}  // namespace kiwi_controller

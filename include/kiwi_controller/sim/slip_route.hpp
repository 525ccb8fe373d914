// Measurements of the slip detector and friction estimate (docs/estimation.md, "Measured") on
// the LockstepStack with the estimator (the node's loop, firmware amplifiers, the plant with
// sim.friction_regions, the simulated IMU): a fixed route across a low-μ patch, an hour of
// random driving on a dry floor, a drive with one wheel's amplifier faulted. Deterministic
// (seeded), simulated time, ROS-free.
#pragma once

#include "kiwi_controller/estimation/slip_estimator.hpp"
#include "kiwi_controller/master/drive_controller.hpp"
#include "kiwi_controller/sim/lockstep_stack.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace sim {

/// One piece of a route: cmd_vel held for duration_s (sent at 50 Hz, as a teleop does).
struct RouteSegment {
  Twist twist = Twist::Zero();
  double duration_s = 0.0;
};

struct SlipRunConfig {
  std::vector<RouteSegment> route;
  bool friction_estimation = true;                  ///< the node's friction_estimation
  double friction_recovery_rate_per_s = 0.02;               ///< friction_recovery_rate_per_s
  estimation::EstimatorConfig estimator;           ///< the node's defaults
  master::DriveControllerConfig drive;             ///< the node's defaults (100 Hz)
  /// The fault injected fault_at_s after the route's start (empty: none), as on sim/inject_fault.
  std::string fault;
  double fault_at_s = -1.0;
  bool record = true;                              ///< keep one RunSample per control cycle
};

/// One control cycle (100 Hz) of a run: what the plot and the CSV show.
struct RunSample {
  double t_s = 0.0;
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();        ///< ground-truth pose x, y, θ
  Eigen::Vector3d odom = Eigen::Vector3d::Zero();         ///< the controller's odometry (IMU term)
  Eigen::Vector3d odom_encoders = Eigen::Vector3d::Zero();  ///< encoder-only dead reckoning
  double speed_mps = 0.0;                                  ///< ground truth |v|
  double command_speed_mps = 0.0;                          ///< |cmd_vel (v_x, v_y)|
  double friction_in_use = 0.0, friction_configured = 0.0;
  bool slip_detected = false;
  bool odometry_aided = false;
  Eigen::Vector3d slip_speed_mps = Eigen::Vector3d::Zero();  ///< plant: r ω_i − J_i·twist
  std::uint8_t slipping = 0;      ///< plant: bit i, wheel i slipped in some step of this cycle
  Eigen::Vector3d floor_mu = Eigen::Vector3d::Zero();     ///< the true μ under each wheel
};

struct SlipRunResult {
  std::string error;                 ///< set when the run could not start (bad parameters)
  double duration_s = 0.0;
  double slip_time_s = 0.0;          ///< physics steps with a wheel slipping × the step
  double slip_distance_m = 0.0;      ///< ground truth travelled during those steps
  int slip_episodes = 0;             ///< true slips (plant), gaps < slip_release_s merged
  int patch_entries = 0;             ///< a wheel went from the outside μ onto a lower one
  int detections = 0;                ///< the detector's rising edges
  int false_detections = 0;          ///< rising edges with no wheel slipping within ±0.2 s
  int undetected_episodes = 0;       ///< true slips the detector never flagged
  std::vector<double> detection_delays_s;  ///< per detected episode: detection − slip onset
  double max_detection_delay_s = 0.0;
  double max_episode_slip_s = 0.0;   ///< the longest episode's slip time
  bool tipped_over = false;
  double min_friction_in_use = 0.0;
  /// Time the μ in use was below the configured one (the limits lowered), in all and while
  /// no wheel had slipped in the last 10 s (without cause).
  double lowered_time_s = 0.0;
  double lowered_without_cause_s = 0.0;
  double last_patch_exit_s = -1.0;   ///< last step any wheel was on a lower μ
  double friction_in_use_at_end = 0.0;
  /// First time after the last patch exit at which μ in use ≥ recovered_fraction · configured.
  double recovered_at_s = -1.0;
  double recovered_fraction = 0.95;
  /// |position| and |yaw| errors at the end against the ground truth: the controller's
  /// odometry (with the IMU term while a wheel slips) and encoder-only dead reckoning.
  double odom_error_m = 0.0, odom_yaw_error_rad = 0.0;
  double encoder_error_m = 0.0, encoder_yaw_error_rad = 0.0;
  double distance_m = 0.0;           ///< ground truth path length
  std::uint64_t imu_samples_used = 0, imu_samples_refused = 0;
  std::vector<RunSample> samples;
};

/// Runs `config.route` on a LockstepStack of `model` and `sim` (with the estimator and
/// sim.imu when sim.imu.enabled), waiting first until the drives are operational (≤ 2 s),
/// then zero commanded for 2 s and until the detector is armed (with sim.imu); after the route, zero is commanded (the route should end
/// with a hold long enough to see the recovery).
SlipRunResult runSlipRoute(const RobotModel& model, const SimParams& sim, const SlipRunConfig& config);

/// Random piecewise-constant twists, held hold_min_s..hold_max_s, |v| ≤ max_speed_mps in a
/// random direction, |ω| ≤ max_angular_radps, every fifth a stop; seeded (std::mt19937_64 with
/// portable draws, the same route on every machine), totalling ≥ duration_s.
std::vector<RouteSegment> randomTwists(std::uint64_t seed, double duration_s, double max_speed_mps,
                                       double max_angular_radps, double hold_min_s = 0.5, double hold_max_s = 3.0);

/// The route across the patch (docs/estimation.md): from rest along +x at 0.8 m/s, a turn to
/// (0.5, 0.5) m/s and ω 0.6 rad/s while on the patch, straight on at 0.8 m/s off it, stop,
/// then held still for hold_s. The patch: patchRegion().
std::vector<RouteSegment> patchRoute(double hold_s = 12.0);
/// The hold after the patch route that lets μ in use recover from the patch's μ to the robot's
/// configured one at `friction_recovery_rate_per_s`, and 4 s more; at least 12 s.
double patchRouteHoldS(double configured_mu, double patch_mu, double friction_recovery_rate_per_s);
/// The patch of the route: x ∈ [1.5, 3.0] m, y ∈ [−2, 2] m, μ = mu.
FrictionRegion patchRegion(double mu = 0.12);

/// The bound on the slip time of one entry into a patch (docs/estimation.md, *Measured*): the
/// detector's delay for a slip whose speed grows at `excess_accel_mps2` (the force a wheel asks
/// beyond μ_patch·N over the robot's mass), plus the time the limits take to act:
///   persistence + t_fill + one control period + one IMU period + slip_release_s,
///   t_fill = −ln(1 − k₁ v_th / a) / k₁   (the complementary filter, pull k₁, absorbs a slip
///                                         speed growing at a: e(t) = a/k₁ (1 − e^(−k₁ t)) reaches v_th)
/// with k₁ = velocity_gain_per_s, v_th = slip_speed_threshold_mps. Infinite when a ≤ k₁ v_th
/// (such a slip is never seen: it creeps, a/k₁ below the threshold).
double slipTimeBoundPerEntry(const estimation::EstimatorConfig& config, double control_period_s, double imu_period_s,
                             double excess_accel_mps2);

/// The excess acceleration of the patch bound: the lightest wheel (static load N_min) asked for
/// the dry floor's usable μ (the limiter's μ·friction_safety) on a floor of patch_mu:
/// (μ_usable − patch_mu)·N_min / m [m/s²]; ≤ 0 when the patch holds what the limiter plans.
double patchExcessAcceleration(const RobotModel& model, double patch_mu);

/// CSV of the samples: t, truth x y θ, odom x y θ, encoder odom x y θ, speed, command speed,
/// mu in use, mu configured, slip detected, aided, slip speed 1..3, slipping 1..3, floor mu 1..3.
std::string samplesCsv(const std::vector<RunSample>& samples);

}  // namespace sim
}  // namespace kiwi_controller

// Plain data shared by the slip detector / friction estimator (src/estimation, Eigen only),
// the control loop that runs it and the ROS node that feeds it (docs/estimation.md).
// Frames: base_link (REP-103: x forward, y left, z up); SI units.
#pragma once

#include <Eigen/Core>

#include <cstdint>

namespace kiwi_controller {
namespace estimation {

/// One IMU sample, already rotated into base_link's axes by the ROS side (the mount's
/// rotation from tf), not yet moved to base_link's origin (the core removes the lever-arm
/// terms α × r + ω × (ω × r) itself, so it needs where the sensor sits).
struct ImuSample {
  double stamp_s = 0.0;                                        ///< sensor time (the robot's clock)
  Eigen::Vector3d angular_velocity_radps = Eigen::Vector3d::Zero();  ///< gyro, base_link axes
  /// Accelerometer: specific force (a − g; +9.81 on z at rest on a level floor), base_link
  /// axes, at the sensor's position.
  Eigen::Vector3d specific_force_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d sensor_position_m = Eigen::Vector3d::Zero();  ///< the sensor in base_link
};

/// The friction parameters a user may change while the robot runs (YAML at start-up,
/// dynamic_reconfigure later). Validated like the YAML; applied between two cycles.
struct FrictionSettings {
  double friction_coefficient = 0.0;  ///< configured μ (the robot YAML's, or set live)
  double friction_safety = 1.0;       ///< fraction of μ the limiter may use, (0, 1]
  /// How fast μ̂ climbs back towards the configured μ while no slip is seen [1/s of μ].
  double friction_recovery_rate_per_s = 0.0;
  bool friction_estimation = true;     ///< false: the limiter uses the configured μ only
};

enum class ImuState : unsigned char {
  kNone,   ///< no sample ever: encoder-only, today's behaviour
  kOk,     ///< samples arrive and are used
  kStale,  ///< samples stopped (or were all refused) for longer than the timeout: encoder-only
};

/// What the estimator says after a cycle; copied into the loop's snapshot.
struct EstimatorStatus {
  ImuState imu = ImuState::kNone;
  double friction_configured = 0.0;   ///< μ configured
  double friction_estimate = 0.0;     ///< μ̂ (= configured when nothing was learnt)
  double friction_in_use = 0.0;       ///< min(configured, μ̂) before the safety factor
  bool slip_detected = false;         ///< this cycle
  /// The detector may flag slips: warmed up and consistent since the filter (re)started.
  bool armed = false;
  std::uint8_t slipping_wheels = 0;   ///< bit i: wheel i judged slipping (0 when not attributable)
  std::uint64_t detections = 0;       ///< rising edges of slip_detected so far
  /// Episodes that did not release within slip_max_duration_s: judged the filter's error,
  /// μ̂ restored to its value before them.
  std::uint64_t episodes_discarded = 0;
  std::uint64_t samples_used = 0;
  std::uint64_t samples_refused = 0;  ///< by the core (time going backwards, queue full ...)
};

}  // namespace estimation
}  // namespace kiwi_controller

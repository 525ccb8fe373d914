// The slip detector, friction estimator and IMU-aided odometry of the drive loop, ROS-free
// (docs/estimation.md). Eigen and the core's robot model only; every state preallocated, no
// allocation per sample or per cycle.
//
// Per IMU sample (addSample): the gyro bias is removed, the specific force is moved to
// base_link's origin (−α×r − ω×(ω×r), α the differentiated gyro), gravity removed (level
// floor), and a body-velocity estimate integrated from it, pulled towards the encoders' twist
// while no slip is seen (a second-order complementary filter that also learns the
// accelerometer's bias). Per cycle (update): the slip speed of each wheel
//   s_i = J_i · (twist_encoders − twist_imu)   (= r ω_i − J_i · twist_imu)
// decides slip (threshold + persistence); at a slip the wheel forces the IMU's acceleration
// implies (core wheelForces, with load transfer) give μ̂ = |F_i| / N_i of the slipping wheel.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/estimation/estimation_types.hpp"

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>

namespace kiwi_controller {
namespace estimation {

/// The detector's tuning (docs/estimation.md, "Parameters").
struct EstimatorConfig {
  double imu_timeout_s = 0.05;             ///< no accepted sample for longer → kStale
  double slip_speed_threshold_mps = 0.03;  ///< |s_i| above this is a slip candidate
  double slip_persistence_s = 0.02;        ///< candidate this long → slip_detected
  double slip_release_s = 0.1;             ///< below threshold this long → slip over
  /// An episode that has not released after this long is the filter's error, not a slip (a
  /// real slip ends once the limits follow μ̂, and the wheels grip again): it is discarded —
  /// μ̂ back to its value before the episode, the filter restarted from the encoders and
  /// armed again only after consistent_arm_s. Without this a false alarm feeds on itself: μ̂
  /// = the utilisation at that moment, the limits drop to safety × it, the next "slip" lowers
  /// μ̂ again.
  double slip_max_duration_s = 2.0;
  /// Detection starts once the filter has learnt the accelerometer's bias: after this long
  /// standing still, or moving_warmup_s of driving, since the filter (re)started, and after
  /// every wheel's slip speed has stayed below half the threshold for consistent_arm_s (a
  /// bias not yet learnt shows as a steady velocity error δ / k1).
  double still_warmup_s = 1.5;   ///< ≈ 5 time constants of the still gains (k1 = 5 /s)
  double moving_warmup_s = 3.0;  ///< 3 / velocity_gain_per_s: the filter's settling time
  double consistent_arm_s = 1.0;
  double min_friction = 0.02;              ///< μ̂ never below (a bad estimate cannot freeze the robot)
  /// Complementary filter: velocity pull k1 [1/s] and accelerometer-bias gain k2 [1/s²]
  /// towards the encoder twist while no slip is seen (critically damped for k1² = 4 k2).
  /// Low enough that a slip is not absorbed before the persistence confirms it (k1 ·
  /// persistence = 2 % of it), high enough that an acceleration error δ of the IMU (lever
  /// arm, gyro bias in ω × v) shows as a velocity error of only δ / k1.
  double velocity_gain_per_s = 1.0;
  double accel_bias_gain_per_s2 = 0.25;
  /// While the encoders say the robot is still (it is: a kiwi cannot slide with its wheels
  /// stopped unless pushed) the filter converges fast: the accelerometer's bias is learnt
  /// in the first seconds after start-up.
  double still_velocity_gain_per_s = 5.0;
  double still_accel_bias_gain_per_s2 = 6.25;
  double gyro_bias_time_constant_s = 2.0;  ///< gyro-bias low-pass while still
  double still_speed_mps = 0.01;           ///< every rim speed below this: the robot is still
  double angular_accel_filter_s = 0.02;    ///< low-pass of the differentiated gyro
  double gravity_mps2 = 9.81;
  /// Samples beyond these are refused (a saturated or broken axis).
  double max_angular_velocity_radps = 30.0;
  double max_specific_force_mps2 = 150.0;
};

/// Empty, or one line naming the first bad field: "imu_timeout_s: must be > 0 s (got 0)".
std::string validate(const EstimatorConfig& config);
/// The checks the robot YAML and dynamic_reconfigure share: "friction_coefficient: must be
/// > 0 (got -1)", "friction_safety: must be within (0, 1] ...", "friction_recovery_rate_per_s: ...".
std::string validateFrictionSettings(const FrictionSettings& settings);

/// The node's default friction_recovery_rate_per_s (docs/estimation.md: slow enough that a
/// robot that learnt μ̂ on a patch cannot exceed the patch's μ within about 4 s of leaving it).
constexpr double kDefaultRecoveryRate_per_s = 0.02;

/// The friction settings the robot YAML gives (its μ and safety factor), with the node's
/// defaults for the rest (docs/estimation.md).
inline FrictionSettings frictionSettingsFrom(const RobotParams& robot, bool friction_estimation = true,
                                             double friction_recovery_rate_per_s = kDefaultRecoveryRate_per_s) {
  FrictionSettings s;
  s.friction_coefficient = robot.friction_coefficient;
  s.friction_safety = robot.friction_safety;
  s.friction_recovery_rate_per_s = friction_recovery_rate_per_s;
  s.friction_estimation = friction_estimation;
  return s;
}

/// Why a sample was refused (EstimatorStatus::samples_refused counts them all).
enum class SampleVerdict : unsigned char { kUsed, kNotFinite, kTimeNotIncreasing, kSaturated };

class SlipEstimator {
 public:
  /// `model` must have dynamics (three wheels) and outlive the estimator (setModel swaps it).
  SlipEstimator(const RobotModel& model, const EstimatorConfig& config, const FrictionSettings& settings);

  /// The live model (mass properties); same wheels. No allocation.
  void setModel(const RobotModel& model) { model_ = &model; }
  /// New friction settings (validated by the caller): the configured μ and safety change now;
  /// μ̂ is kept, capped at the new configured μ.
  void setSettings(const FrictionSettings& settings);

  /// One IMU sample. `now_s` is the loop's clock at which it was taken from the queue
  /// (staleness is judged on that clock, integration on the sample's own stamps).
  SampleVerdict addSample(const ImuSample& sample, double now_s);
  /// A sample the queue could not hold (counted as refused).
  void countRefused(std::uint64_t n = 1) { status_.samples_refused += n; }

  /// Once per cycle, after the wheels' feedback: `encoder_twist` the forward kinematics of
  /// the wheels' speeds, `encoder_valid` false when the feedback is not fresh.
  void update(double now_s, const Twist& encoder_twist, bool encoder_valid);

  const EstimatorStatus& status() const { return status_; }
  const FrictionSettings& settings() const { return settings_; }
  const EstimatorConfig& config() const { return config_; }
  /// μ the limiter uses this cycle (before the safety factor): min(configured, μ̂), or the
  /// configured μ when estimation is disabled.
  double frictionInUse() const { return status_.friction_in_use; }

  /// The IMU's body twist (v_x, v_y from the filter, ω the unbiased gyro), valid when
  /// status().imu == kOk.
  const Twist& imuTwist() const { return imu_twist_; }
  /// True when odometry should integrate imuTwist() instead of the encoders this cycle: the
  /// IMU is ok and some wheel's slip speed exceeds the threshold (already before the
  /// persistence confirms it, so the first slipping cycles do not enter the pose).
  bool odometryAided() const { return odometry_aided_; }
  /// s_i = J_i (twist_encoders − twist_imu) of the last update [m/s].
  const Eigen::Vector3d& slipSpeeds_mps() const { return slip_speed_; }
  /// Body acceleration at base_link's origin (a_x, a_y, α) of the last sample, less the learnt
  /// accelerometer bias.
  const Eigen::Vector3d& bodyAcceleration() const { return body_accel_; }
  const Eigen::Vector3d& gyroBias_radps() const { return gyro_bias_; }
  const Eigen::Vector2d& accelBias_mps2() const { return accel_bias_; }
  /// μ̂ measured by the last slip episode (0 before any).
  double lastEpisodeFriction() const { return last_episode_mu_; }

 private:
  void resetFilter(const Twist& twist);

  const RobotModel* model_;
  EstimatorConfig config_;
  FrictionSettings settings_;
  EstimatorStatus status_;

  // IMU preprocessing and the velocity filter.
  bool have_sample_ = false;
  bool filter_initialised_ = false;
  double last_stamp_s_ = 0.0;
  double last_accept_now_s_ = -1e300;
  Eigen::Vector3d last_gyro_ = Eigen::Vector3d::Zero();
  double angular_accel_ = 0.0;
  Eigen::Vector3d gyro_bias_ = Eigen::Vector3d::Zero();
  Eigen::Vector2d accel_bias_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_ = Eigen::Vector2d::Zero();
  Eigen::Vector3d body_accel_ = Eigen::Vector3d::Zero();
  Twist imu_twist_ = Twist::Zero();

  // Per cycle.
  Twist encoder_twist_ = Twist::Zero();
  bool encoder_valid_ = false;
  bool still_ = false;
  bool slip_active_ = false;
  bool candidate_ = false;    ///< some |s_i| above the threshold at the last update
  double still_learnt_s_ = 0.0, moving_learnt_s_ = 0.0;  ///< since the filter (re)started
  double consistent_s_ = 0.0;  ///< every slip speed below half the threshold this long
  bool armed_ = false;
  double estimate_before_episode_ = 0.0;
  double last_update_s_ = 0.0;
  bool have_update_ = false;
  double candidate_s_ = 0.0;  ///< how long some wheel has been above the threshold
  double clear_s_ = 0.0;      ///< how long every wheel has been below it (while slip_active_)
  double episode_s_ = 0.0;    ///< how long the present slip has lasted
  Eigen::Vector3d slip_speed_ = Eigen::Vector3d::Zero();
  bool odometry_aided_ = false;
  // The running friction ratio of the slipping wheel(s) in the current episode.
  double episode_mu_sum_ = 0.0;
  int episode_mu_count_ = 0;
  double last_episode_mu_ = 0.0;
  double estimate_ = 0.0;  ///< μ̂
};

/// A fixed-size single-producer single-consumer queue of IMU samples (the ROS callback
/// thread pushes, the loop pops). Lock-free, no allocation after construction.
template <std::size_t N>
class ImuRing {
  static_assert((N & (N - 1)) == 0, "ImuRing size must be a power of two");

 public:
  /// Producer side. False (and counted) when full: the sample is dropped.
  bool push(const ImuSample& s) {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= N) {
      overflows_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    slots_[head & (N - 1)] = s;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  /// Consumer side. False when empty.
  bool pop(ImuSample& out) {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail & (N - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  /// Overflows so far (any thread).
  std::uint64_t overflows() const { return overflows_.load(std::memory_order_relaxed); }
  static constexpr std::size_t capacity() { return N; }

 private:
  std::array<ImuSample, N> slots_{};
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::atomic<std::uint64_t> overflows_{0};
};

}  // namespace estimation
}  // namespace kiwi_controller

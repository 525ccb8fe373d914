// A MEMS IMU on the simulated base (TDK ICM-42688-P by default, docs/simulator.md): gyro and
// accelerometer with white noise, a turn-on bias drawn per run, a bias random walk and
// saturation at the full-scale range. ROS-free, no allocation after construction.
//
// Frames: the IMU sits at mount_xyz in base_link, its axes rotated by mount_rpy (R = Rz(yaw)
// Ry(pitch) Rx(roll), as URDF/tf: a vector v in the IMU frame is R v in base_link).
// The gyro measures the body's angular velocity (0, 0, ω), the accelerometer the specific
// force at the mount point: a_mount − g_vec = a_mount + (0, 0, g) in base_link (the floor is
// level), both rotated into the IMU frame by Rᵀ.
// Sampling: one sample per rate period T (a whole number of physics steps), stamped at the
// period's end; the sensor's signal is the box-car mean over the period (an integrating
// decimation filter: no aliasing of the 1 kHz physics into 200 Hz), then bias and white noise
// with σ = density·sqrt(rate_hz) (continuous white noise averaged over T), then clamping.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <string>

namespace kiwi_controller {
namespace sim {

/// Error model of one part. Defaults: ICM-42688-P (datasheet DS-000347), low-noise mode,
/// ±2000 °/s and ±16 g ranges; the random walks are not in the datasheet (docs/simulator.md).
struct ImuNoiseParams {
  double gyro_noise_density_rad_s_sqrt_hz = 2.8e-3 * M_PI / 180.0;     ///< 2.8 mdps/√Hz
  double gyro_bias_initial_rad_s = 0.5 * M_PI / 180.0;                 ///< ±0.5 °/s ZRO tolerance
  double gyro_bias_random_walk_rad_s2_sqrt_hz = 3.0e-5;                ///< bias drift per √s
  double gyro_full_scale_rad_s = 2000.0 * M_PI / 180.0;                ///< ±2000 °/s
  double accel_noise_density_mps2_sqrt_hz = 70e-6 * 9.80665;           ///< 70 µg/√Hz
  double accel_bias_initial_mps2 = 0.020 * 9.80665;                    ///< ±20 mg zero-g tolerance
  double accel_bias_random_walk_mps3_sqrt_hz = 3.0e-4;                 ///< bias drift per √s
  double accel_full_scale_mps2 = 16.0 * 9.80665;                       ///< ±16 g
};

/// `sim.imu` (config/sim.yaml). Not enabled by default: no IMU, as before.
struct ImuParams {
  bool enabled = false;
  std::uint32_t rate_hz = 200;          ///< must divide sim.physics_rate_hz
  std::string frame_id = "imu_link";
  bool publish_tf = true;               ///< kiwi_sim: static tf base_link → frame_id
  Eigen::Vector3d mount_xyz_m = Eigen::Vector3d::Zero();    ///< in base_link
  Eigen::Vector3d mount_rpy_rad = Eigen::Vector3d::Zero();  ///< roll, pitch, yaw
  std::uint64_t seed = 1;               ///< turn-on biases and noise; same seed → same samples
  ImuNoiseParams noise;
};

/// Empty when valid, else one line naming the key ("sim.imu.rate_hz: must divide ...").
/// Only checked when enabled (a physics rate the disabled IMU's 200 Hz does not divide stays valid).
std::string validate(const ImuParams& imu, std::uint32_t physics_rate_hz);

/// One output sample, in the IMU frame.
struct ImuReading {
  std::int64_t stamp_ns = 0;  ///< simulated time at the end of the sample period
  Eigen::Vector3d angular_velocity_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d linear_acceleration_mps2 = Eigen::Vector3d::Zero();  ///< specific force
  bool saturated = false;     ///< some axis was clamped at its full scale
};

/// R of mount_rpy (IMU frame → base_link).
Eigen::Matrix3d mountRotation(const Eigen::Vector3d& rpy_rad);

class ImuModel {
 public:
  /// `params` valid (validate); `gravity_mps2` the plant's g.
  ImuModel(const ImuParams& params, std::uint32_t physics_rate_hz, double gravity_mps2);

  /// After one physics step of the plant: ω at the step's start and end, the CoG's inertial
  /// acceleration over the step (ContactReport::cog_acceleration: a_x, a_y in base_link at the
  /// step's end, ξ), the CoG's (x, y) in base_link, and the simulated time at the step's end.
  /// Returns true when this step completed a sample (reading()).
  bool addStep(double omega_start_rad_s, double omega_end_rad_s, const Eigen::Vector3d& cog_acceleration,
               const Eigen::Vector2d& cog_xy_m, std::int64_t time_end_ns);

  const ImuReading& reading() const { return reading_; }
  /// The last sample without bias, noise or clamping (the truth the tests compare with).
  const ImuReading& idealReading() const { return ideal_; }
  const Eigen::Vector3d& gyroBias() const { return gyro_bias_; }
  const Eigen::Vector3d& accelBias() const { return accel_bias_; }
  const ImuParams& params() const { return params_; }
  const Eigen::Matrix3d& rotation() const { return rotation_; }
  /// sensor_msgs/Imu covariance diagonals: (density·sqrt(rate))² [(rad/s)², (m/s²)²].
  double gyroVariance() const { return gyro_sigma_ * gyro_sigma_; }
  double accelVariance() const { return accel_sigma_ * accel_sigma_; }

 private:
  double gaussian();
  double uniform();  // [0, 1), 53 bits from the engine (portable, unlike std::*_distribution)

  ImuParams params_;
  Eigen::Matrix3d rotation_;
  double gravity_mps2_;
  double step_s_;
  int steps_per_sample_;
  double gyro_sigma_, accel_sigma_, gyro_walk_sigma_, accel_walk_sigma_;
  std::mt19937_64 rng_;
  bool spare_valid_ = false;
  double spare_ = 0.0;
  Eigen::Vector3d gyro_bias_, accel_bias_;
  int steps_ = 0;
  double omega_sum_ = 0.0;
  Eigen::Vector2d accel_sum_ = Eigen::Vector2d::Zero();
  ImuReading reading_, ideal_;
};

}  // namespace sim
}  // namespace kiwi_controller

// The node's IMU input, ROS-free: the checks a sensor_msgs/Imu sample must pass before the
// slip detector may use it (finite, provided, not saturated, time moving forward), and its
// rotation into base_link's axes with the sensor's mount from tf (docs/node.md, IMU).
#pragma once

#include "kiwi_controller/estimation/estimation_types.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace node {

constexpr double kStandardGravity_mps2 = 9.80665;

/// The node's IMU parameters (`~use_imu`, `~imu_gyro_range_radps`, `~imu_accel_range_mps2`).
/// The full scales default to a typical MEMS part's widest ranges, ±2000 °/s and ±16 g
/// (TDK ICM-42688-P, Bosch BMI088's gyro): a reading at or beyond them is clipped, not a
/// measurement.
struct ImuInputConfig {
  bool use_imu = true;
  double gyro_range_radps = 2000.0 * M_PI / 180.0;          ///< 34.9066 rad/s
  double accel_range_mps2 = 16.0 * kStandardGravity_mps2;   ///< 156.906 m/s²
};

/// One line per bad field, "imu_gyro_range_radps: must be within 0.1..1000 rad/s (got -1)";
/// empty when usable.
std::vector<std::string> validate(const ImuInputConfig& config);

/// The fields of one sensor_msgs/Imu message the node uses, in the sensor's own frame.
struct ImuMessage {
  double stamp_s = 0.0;  ///< header.stamp
  Eigen::Vector3d angular_velocity_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d linear_acceleration_mps2 = Eigen::Vector3d::Zero();
  /// Element 0 of the covariances: −1 means the message has no such measurement
  /// (sensor_msgs/Imu's convention).
  double angular_velocity_covariance0 = 0.0;
  double linear_acceleration_covariance0 = 0.0;
};

enum class ImuProblem : std::uint8_t {
  kNone,
  kNotProvided,         ///< covariance[0] = −1
  kNotFinite,           ///< NaN or ±Inf in angular_velocity or linear_acceleration
  kSaturated,           ///< |value| at or beyond the full scale
  kStampNotSet,         ///< header.stamp 0
  kStampNotIncreasing,  ///< not after the previous message's (frozen or going back)
};

struct ImuVerdict {
  ImuProblem problem = ImuProblem::kNone;
  /// What is wrong, naming the field: "angular_velocity.z is nan",
  /// "linear_acceleration.x is 160 m/s^2, at the full scale (imu_accel_range_mps2 156.906)".
  std::string reason;
  /// The same without the values ("linear_acceleration.x saturated"): one throttle per key,
  /// so a flood of one problem gives one line a second and two problems both reach the log.
  std::string key;
  bool ok() const { return problem == ImuProblem::kNone; }
};

/// Checks IMU messages in arrival order. The stamp is compared with the previous message's,
/// whatever that one's verdict: a frozen stamp is refused every time, a stamp that jumped
/// back (a restarted publisher) once.
class ImuValidator {
 public:
  explicit ImuValidator(const ImuInputConfig& config) : config_(config) {}
  ImuVerdict check(const ImuMessage& m);

 private:
  ImuInputConfig config_;
  double previous_stamp_s_ = -std::numeric_limits<double>::infinity();
};

/// Where the sensor sits: base_link ← the message's frame (tf's lookupTransform(base_link,
/// header.frame_id)).
struct ImuMount {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
};

/// "" or why a mount from tf cannot be used (not finite, not a rotation).
std::string validateMount(const ImuMount& mount);

/// A checked message as the estimator's sample: gyro and specific force rotated into
/// base_link's axes, the sensor's position from the mount, the stamp moved to the loop's
/// clock by `clock_offset_s` (loop clock − ROS clock at receipt).
estimation::ImuSample toBaseLink(const ImuMessage& m, const ImuMount& mount, double clock_offset_s);

/// What the node did with the messages, for the "friction" diagnostics.
struct ImuInputStats {
  std::uint64_t received = 0;
  std::uint64_t accepted = 0;  ///< passed the checks and handed to the loop
  std::uint64_t refused = 0;   ///< by the checks above, or for want of a mount
  std::string last_refusal;    ///< the reason of the latest refusal
  bool last_was_refused = false;  ///< the latest message was refused
  double last_message_s = -1e300;  ///< when the latest arrived (the loop's clock)
  std::string mount;               ///< "'imu_link' at (0.1, 0.05, 0.15) m", once tf gave it
};

}  // namespace node
}  // namespace kiwi_controller

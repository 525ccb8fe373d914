// Synthetic IMU samples from exact planar rigid-body motion, with the noise of a MEMS part
// (TDK ICM-42688-P datasheet: gyro 0.0028 °/s/√Hz, accelerometer 70 µg/√Hz), sampled at
// 200 Hz with a 100 Hz bandwidth, plus a constant bias the test chooses.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/estimation/estimation_types.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <random>

namespace kiwi_test {

using kiwi_controller::Twist;
using kiwi_controller::estimation::ImuSample;

struct ImuNoise {
  double gyro_density_radps_rthz = 0.0028 * M_PI / 180.0;
  double accel_density_mps2_rthz = 70e-6 * 9.81;
  double bandwidth_hz = 100.0;
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias_mps2 = Eigen::Vector3d::Zero();
  double gyro_sigma() const { return gyro_density_radps_rthz * std::sqrt(bandwidth_hz); }
  double accel_sigma() const { return accel_density_mps2_rthz * std::sqrt(bandwidth_hz); }
};

/// The sample at `position` of a body moving with `twist` and `twist_rate` (base_link), with
/// `origin_accel` the inertial acceleration of base_link's origin in base_link axes.
inline ImuSample imuAt(double stamp_s, const Twist& twist, double angular_accel, const Eigen::Vector2d& origin_accel,
                       const Eigen::Vector3d& position, const ImuNoise& noise, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d w(0.0, 0.0, twist.z()), alpha(0.0, 0.0, angular_accel);
  Eigen::Vector3d a(origin_accel.x(), origin_accel.y(), 9.81);
  a += alpha.cross(position) + w.cross(w.cross(position));
  ImuSample s;
  s.stamp_s = stamp_s;
  s.sensor_position_m = position;
  for (int k = 0; k < 3; ++k) {
    s.angular_velocity_radps(k) = w(k) + noise.gyro_bias_radps(k) + noise.gyro_sigma() * n(rng);
    s.specific_force_mps2(k) = a(k) + noise.accel_bias_mps2(k) + noise.accel_sigma() * n(rng);
  }
  return s;
}

/// Inertial acceleration of base_link's origin in base_link: v̇ + ω ẑ × v.
inline Eigen::Vector2d originAccel(const Twist& twist, const Twist& rate) {
  return {rate.x() - twist.z() * twist.y(), rate.y() + twist.z() * twist.x()};
}

}  // namespace kiwi_test

#include "kiwi_controller/sim/imu_model.hpp"

#include "kiwi_controller/common/format_number.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace sim {

Eigen::Matrix3d mountRotation(const Eigen::Vector3d& rpy) {
  const double cr = std::cos(rpy.x()), sr = std::sin(rpy.x());
  const double cp = std::cos(rpy.y()), sp = std::sin(rpy.y());
  const double cy = std::cos(rpy.z()), sy = std::sin(rpy.z());
  Eigen::Matrix3d rx, ry, rz;
  rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
  ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
  rz << cy, -sy, 0, sy, cy, 0, 0, 0, 1;
  return rz * ry * rx;
}

std::string validate(const ImuParams& p, std::uint32_t physics_rate_hz) {
  if (!p.enabled) return {};
  if (p.rate_hz == 0 || p.rate_hz > physics_rate_hz || physics_rate_hz % p.rate_hz != 0)
    return "sim.imu.rate_hz: must divide sim.physics_rate_hz (" + std::to_string(physics_rate_hz) + "; got " +
           std::to_string(p.rate_hz) + ")";
  if (p.frame_id.empty() || p.frame_id.find_first_of(" \t/") != std::string::npos)
    return "sim.imu.frame_id: must be a tf frame name without spaces or '/' (got '" + p.frame_id + "')";
  if (!p.mount_xyz_m.allFinite()) return "sim.imu.mount_xyz: must be finite";
  if (!p.mount_rpy_rad.allFinite()) return "sim.imu.mount_rpy: must be finite";
  const ImuNoiseParams& n = p.noise;
  const std::pair<const char*, double> non_negative[] = {
      {"sim.imu.gyro_noise_density_rad_s_sqrt_hz", n.gyro_noise_density_rad_s_sqrt_hz},
      {"sim.imu.gyro_bias_initial_rad_s", n.gyro_bias_initial_rad_s},
      {"sim.imu.gyro_bias_random_walk_rad_s2_sqrt_hz", n.gyro_bias_random_walk_rad_s2_sqrt_hz},
      {"sim.imu.accel_noise_density_mps2_sqrt_hz", n.accel_noise_density_mps2_sqrt_hz},
      {"sim.imu.accel_bias_initial_mps2", n.accel_bias_initial_mps2},
      {"sim.imu.accel_bias_random_walk_mps3_sqrt_hz", n.accel_bias_random_walk_mps3_sqrt_hz}};
  for (const auto& [key, v] : non_negative)
    if (!(std::isfinite(v) && v >= 0.0)) return std::string(key) + ": must be a finite number >= 0" + gotValue(v);
  if (!(std::isfinite(n.gyro_full_scale_rad_s) && n.gyro_full_scale_rad_s > 0.0))
    return "sim.imu.gyro_full_scale_rad_s: must be a finite number > 0" + gotValue(n.gyro_full_scale_rad_s);
  if (!(std::isfinite(n.accel_full_scale_mps2) && n.accel_full_scale_mps2 > 10.0))
    return "sim.imu.accel_full_scale_mps2: must be a finite number > 10 (it must hold gravity)" +
           gotValue(n.accel_full_scale_mps2);
  return {};
}

ImuModel::ImuModel(const ImuParams& params, std::uint32_t physics_rate_hz, double gravity_mps2)
    : params_(params),
      rotation_(mountRotation(params.mount_rpy_rad)),
      gravity_mps2_(gravity_mps2),
      step_s_(1.0 / physics_rate_hz),
      steps_per_sample_(static_cast<int>(physics_rate_hz / std::max<std::uint32_t>(1, params.rate_hz))),
      rng_(params.seed) {
  const ImuNoiseParams& n = params.noise;
  const double rate = static_cast<double>(params.rate_hz);
  gyro_sigma_ = n.gyro_noise_density_rad_s_sqrt_hz * std::sqrt(rate);
  accel_sigma_ = n.accel_noise_density_mps2_sqrt_hz * std::sqrt(rate);
  gyro_walk_sigma_ = n.gyro_bias_random_walk_rad_s2_sqrt_hz * std::sqrt(1.0 / rate);
  accel_walk_sigma_ = n.accel_bias_random_walk_mps3_sqrt_hz * std::sqrt(1.0 / rate);
  // Turn-on bias: uniform within the datasheet's ± tolerance, per axis.
  for (int k = 0; k < 3; ++k) gyro_bias_(k) = n.gyro_bias_initial_rad_s * (2.0 * uniform() - 1.0);
  for (int k = 0; k < 3; ++k) accel_bias_(k) = n.accel_bias_initial_mps2 * (2.0 * uniform() - 1.0);
}

double ImuModel::uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }

double ImuModel::gaussian() {
  if (spare_valid_) {
    spare_valid_ = false;
    return spare_;
  }
  const double u1 = 1.0 - uniform();  // (0, 1]
  const double u2 = uniform();
  const double radius = std::sqrt(-2.0 * std::log(u1));
  spare_ = radius * std::sin(2.0 * M_PI * u2);
  spare_valid_ = true;
  return radius * std::cos(2.0 * M_PI * u2);
}

bool ImuModel::addStep(double omega_start, double omega_end, const Eigen::Vector3d& cog_acceleration,
                       const Eigen::Vector2d& cog_xy, std::int64_t time_end_ns) {
  // The mount point's inertial acceleration over the step, in base_link at the step's end,
  // from the same discrete rigid-body motion as the plant's CoG: a_P = a_cog + Δ(ω ẑ×d)/dt
  // with d = r − c and the step's frame rotation (→ α×d − ω² d).
  const Eigen::Vector2d d = params_.mount_xyz_m.head<2>() - cog_xy;
  const Eigen::Vector2d zd(-d.y(), d.x());
  const double turn = -omega_start * step_s_;
  const double c = std::cos(turn), s = std::sin(turn);
  const Eigen::Vector2d zd_rotated(c * zd.x() - s * zd.y(), s * zd.x() + c * zd.y());
  accel_sum_ += cog_acceleration.head<2>() + (omega_end * zd - omega_start * zd_rotated) / step_s_;
  omega_sum_ += omega_start;  // the plant turns by ω_start·dt: the mean is Δθ / T
  if (++steps_ < steps_per_sample_) return false;

  const double inv = 1.0 / steps_;
  const Eigen::Vector3d omega_base(0.0, 0.0, omega_sum_ * inv);
  const Eigen::Vector3d force_base(accel_sum_.x() * inv, accel_sum_.y() * inv, gravity_mps2_);
  steps_ = 0;
  omega_sum_ = 0.0;
  accel_sum_.setZero();

  ideal_.stamp_ns = time_end_ns;
  ideal_.angular_velocity_rad_s = rotation_.transpose() * omega_base;
  ideal_.linear_acceleration_mps2 = rotation_.transpose() * force_base;
  ideal_.saturated = false;

  reading_.stamp_ns = time_end_ns;
  reading_.saturated = false;
  const ImuNoiseParams& n = params_.noise;
  for (int k = 0; k < 3; ++k) {
    double w = ideal_.angular_velocity_rad_s(k) + gyro_bias_(k) + gyro_sigma_ * gaussian();
    double a = ideal_.linear_acceleration_mps2(k) + accel_bias_(k) + accel_sigma_ * gaussian();
    if (std::abs(w) > n.gyro_full_scale_rad_s) {
      w = std::copysign(n.gyro_full_scale_rad_s, w);
      reading_.saturated = true;
    }
    if (std::abs(a) > n.accel_full_scale_mps2) {
      a = std::copysign(n.accel_full_scale_mps2, a);
      reading_.saturated = true;
    }
    reading_.angular_velocity_rad_s(k) = w;
    reading_.linear_acceleration_mps2(k) = a;
  }
  // The bias wanders for the next period (random walk: σ grows as sqrt(t)).
  for (int k = 0; k < 3; ++k) gyro_bias_(k) += gyro_walk_sigma_ * gaussian();
  for (int k = 0; k < 3; ++k) accel_bias_(k) += accel_walk_sigma_ * gaussian();
  return true;
}

}  // namespace sim
}  // namespace kiwi_controller

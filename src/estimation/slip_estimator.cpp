#include "kiwi_controller/estimation/slip_estimator.hpp"

#include "kiwi_controller/common/field_check.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace estimation {

// One row a field: its rule, its name (the member's own, so the message cannot drift from
// it) and the unit its message gives.
#define KIWI_ESTIMATOR_RULES(ROW)                          \
  ROW(positive, imu_timeout_s, " s")                       \
  ROW(positive, slip_speed_threshold_mps, " m/s")          \
  ROW(nonNegative, slip_persistence_s, " s")               \
  ROW(positive, slip_release_s, " s")                      \
  ROW(positive, slip_max_duration_s, " s")                 \
  ROW(nonNegative, consistent_arm_s, " s")                 \
  ROW(nonNegative, still_warmup_s, " s")                   \
  ROW(nonNegative, moving_warmup_s, " s")                  \
  ROW(positive, min_friction, "")                          \
  ROW(positive, velocity_gain_per_s, " 1/s")               \
  ROW(positive, still_velocity_gain_per_s, " 1/s")         \
  ROW(nonNegative, still_accel_bias_gain_per_s2, " 1/s^2") \
  ROW(nonNegative, accel_bias_gain_per_s2, " 1/s^2")       \
  ROW(positive, gyro_bias_time_constant_s, " s")           \
  ROW(positive, still_speed_mps, " m/s")                   \
  ROW(positive, angular_accel_filter_s, " s")              \
  ROW(positive, gravity_mps2, " m/s^2")                    \
  ROW(positive, max_angular_velocity_radps, " rad/s")      \
  ROW(positive, max_specific_force_mps2, " m/s^2")

std::string validate(const EstimatorConfig& c) {
#define KIWI_ESTIMATOR_RULE(rule, field, unit) rule(#field, c.field, unit),
  return checkFields("", {KIWI_ESTIMATOR_RULES(KIWI_ESTIMATOR_RULE)});
#undef KIWI_ESTIMATOR_RULE
}
#undef KIWI_ESTIMATOR_RULES

std::string validateFrictionSettings(const FrictionSettings& s) {
  if (!(std::isfinite(s.friction_coefficient) && s.friction_coefficient > 0.0 && s.friction_coefficient <= 2.0))
    return "friction_coefficient: must be within (0, 2]" + gotValue(s.friction_coefficient);
  if (!(std::isfinite(s.friction_safety) && s.friction_safety > 0.0 && s.friction_safety <= 1.0))
    return "friction_safety: must be within (0, 1], the fraction of mu the limiter may use" +
           gotValue(s.friction_safety);
  if (!(std::isfinite(s.friction_recovery_rate_per_s) && s.friction_recovery_rate_per_s >= 0.0 && s.friction_recovery_rate_per_s <= 10.0))
    return "friction_recovery_rate_per_s: must be within [0, 10] 1/s" + gotValue(s.friction_recovery_rate_per_s);
  return {};
}

SlipEstimator::SlipEstimator(const RobotModel& model, const EstimatorConfig& config, const FrictionSettings& settings)
    : model_(&model), config_(config), settings_(settings), estimate_(settings.friction_coefficient) {
  status_.friction_configured = settings.friction_coefficient;
  status_.friction_estimate = estimate_;
  status_.friction_in_use = settings.friction_coefficient;
}

void SlipEstimator::setSettings(const FrictionSettings& settings) {
  settings_ = settings;
  if (status_.imu == ImuState::kNone) estimate_ = settings.friction_coefficient;
  estimate_ = std::min(estimate_, settings.friction_coefficient);
  status_.friction_configured = settings.friction_coefficient;
  status_.friction_estimate = estimate_;
  status_.friction_in_use = settings.friction_estimation
                                ? std::min(settings.friction_coefficient, std::max(config_.min_friction, estimate_))
                                : settings.friction_coefficient;
}

void SlipEstimator::resetFilter(const Twist& twist) {
  velocity_ = twist.head<2>();
  imu_twist_.head<2>() = velocity_;
  filter_initialised_ = true;
}

SampleVerdict SlipEstimator::addSample(const ImuSample& s, double now_s) {
  if (!std::isfinite(s.stamp_s) || !s.angular_velocity_radps.allFinite() || !s.specific_force_mps2.allFinite() ||
      !s.sensor_position_m.allFinite()) {
    ++status_.samples_refused;
    return SampleVerdict::kNotFinite;
  }
  if (s.angular_velocity_radps.cwiseAbs().maxCoeff() >= config_.max_angular_velocity_radps ||
      s.specific_force_mps2.cwiseAbs().maxCoeff() >= config_.max_specific_force_mps2) {
    ++status_.samples_refused;
    return SampleVerdict::kSaturated;
  }
  if (have_sample_ && s.stamp_s <= last_stamp_s_) {
    ++status_.samples_refused;
    return SampleVerdict::kTimeNotIncreasing;
  }
  const double dt = have_sample_ ? s.stamp_s - last_stamp_s_ : 0.0;
  // A gap longer than the timeout: nothing is integrated across it.
  const bool continuous = have_sample_ && dt <= config_.imu_timeout_s;
  if (!continuous) filter_initialised_ = false;

  // Gyro bias while the encoders say the robot is still (and nothing slips).
  if (continuous && still_ && !slip_active_) {
    const double k = dt / (config_.gyro_bias_time_constant_s + dt);
    // (less the yaw rate the encoders see: a creep below still_speed_mps is not bias)
    const Eigen::Vector3d turning(0.0, 0.0, encoder_twist_.z());
    gyro_bias_ += k * (s.angular_velocity_radps - turning - gyro_bias_);
  }
  const Eigen::Vector3d w = s.angular_velocity_radps - gyro_bias_;
  if (continuous) {
    const double raw = (w.z() - last_gyro_.z()) / dt;
    angular_accel_ += dt / (config_.angular_accel_filter_s + dt) * (raw - angular_accel_);
  } else {
    angular_accel_ = 0.0;
  }
  last_gyro_ = w;

  // Acceleration of base_link's origin: a_o = f + g − α × r − ω × (ω × r) (level floor).
  const Eigen::Vector3d& r = s.sensor_position_m;
  const Eigen::Vector3d alpha(0.0, 0.0, angular_accel_);
  Eigen::Vector3d a = s.specific_force_mps2;
  a.z() -= config_.gravity_mps2;
  a -= alpha.cross(r) + w.cross(w.cross(r));
  // Less the accelerometer bias the filter has learnt: the forces of μ̂ follow from it (a
  // turn-on offset of 0.2 m/s² is 0.02 of μ·g, as much as the error μ̂ may have).
  body_accel_ = {a.x() - accel_bias_.x(), a.y() - accel_bias_.y(), angular_accel_};

  // Body velocity: v̇ = a − ω ẑ × v − b_a, pulled towards the encoders' twist while no slip
  // is seen (the pull's integral b_a is the accelerometer's bias).
  if (continuous && filter_initialised_) {
    Eigen::Vector2d vdot(a.x() + w.z() * velocity_.y(), a.y() - w.z() * velocity_.x());
    vdot -= accel_bias_;
    // Paused while a slip is confirmed (it must not be learnt as bias). Not while only a
    // candidate: the pull is slow (k1 · persistence ≈ 1 % of the slip absorbed), and a filter
    // that stopped learning at every candidate could not recover from its own error.
    if (encoder_valid_ && !slip_active_) {
      const Eigen::Vector2d e = encoder_twist_.head<2>() - velocity_;
      vdot += (still_ ? config_.still_velocity_gain_per_s : config_.velocity_gain_per_s) * e;
      accel_bias_ -= (still_ ? config_.still_accel_bias_gain_per_s2 : config_.accel_bias_gain_per_s2) * dt * e;
    }
    velocity_ += dt * vdot;
  }
  imu_twist_ = {velocity_.x(), velocity_.y(), w.z()};

  have_sample_ = true;
  last_stamp_s_ = s.stamp_s;
  last_accept_now_s_ = now_s;
  ++status_.samples_used;
  return SampleVerdict::kUsed;
}

void SlipEstimator::update(double now_s, const Twist& encoder_twist, bool encoder_valid) {
  const double dt = have_update_ ? std::max(0.0, now_s - last_update_s_) : 0.0;
  have_update_ = true;
  last_update_s_ = now_s;
  encoder_twist_ = encoder_twist;
  encoder_valid_ = encoder_valid && encoder_twist.allFinite();

  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWheels, 1> rim = model_->inverse_jacobian * encoder_twist;
  still_ = encoder_valid_ && rim.cwiseAbs().maxCoeff() < config_.still_speed_mps;

  if (!have_sample_) {
    status_.imu = ImuState::kNone;
  } else if (now_s - last_accept_now_s_ > config_.imu_timeout_s) {
    status_.imu = ImuState::kStale;
  } else {
    status_.imu = ImuState::kOk;
  }

  odometry_aided_ = false;
  std::uint8_t mask = 0;
  if (status_.imu != ImuState::kOk || !encoder_valid_) {
    // Encoder-only: nothing is detected; the filter restarts from the encoders later.
    filter_initialised_ = filter_initialised_ && status_.imu == ImuState::kOk;
    slip_active_ = false;
    candidate_s_ = clear_s_ = 0.0;
    candidate_ = false;
    slip_speed_.setZero();
  } else {
    if (!filter_initialised_) {
      resetFilter(encoder_twist_);
      still_learnt_s_ = moving_learnt_s_ = consistent_s_ = 0.0;
      armed_ = false;
    }
    // Armed once the accelerometer's bias is learnt: after still_warmup_s standing still or
    // moving_warmup_s of driving (3 / k1, the filter's settling time) since it (re)started.
    if (still_) still_learnt_s_ += dt; else moving_learnt_s_ += dt;
    const Twist diff = encoder_twist_ - imu_twist_;
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWheels, 1> s = model_->inverse_jacobian * diff;
    for (int i = 0; i < 3; ++i) slip_speed_(i) = s(i);
    // Armed (latched until the filter restarts) once warmed up and consistent for a while.
    if (!armed_) {
      if (slip_speed_.cwiseAbs().maxCoeff() < 0.5 * config_.slip_speed_threshold_mps) consistent_s_ += dt;
      else consistent_s_ = 0.0;
      armed_ = (still_learnt_s_ >= config_.still_warmup_s || moving_learnt_s_ >= config_.moving_warmup_s) &&
               consistent_s_ >= config_.consistent_arm_s;
    }
    const bool armed = armed_;
    for (int i = 0; i < 3; ++i)
      if (std::abs(slip_speed_(i)) > config_.slip_speed_threshold_mps) mask |= std::uint8_t(1u << i);
    if (!armed) mask = 0;
    const bool candidate = mask != 0;
    candidate_ = candidate;
    odometry_aided_ = slip_active_;
    if (candidate) {
      candidate_s_ += dt;
      clear_s_ = 0.0;
    } else {
      candidate_s_ = 0.0;
      clear_s_ += dt;
    }
    if (!slip_active_ && candidate && candidate_s_ >= config_.slip_persistence_s - 1e-9) {
      slip_active_ = true;
      odometry_aided_ = true;
      ++status_.detections;
      estimate_before_episode_ = estimate_;
      episode_mu_sum_ = 0.0;
      episode_mu_count_ = 0;
      episode_s_ = 0.0;
    }
    if (slip_active_) {
      episode_s_ += dt;
      if (candidate) {
        // The forces the floor transmitted (IMU acceleration → CoG acceleration → wheel
        // forces, with load transfer); a slipping wheel transmits μ N_i.
        const RobotParams& p = model_->params;
        const double wz = imu_twist_.z(), xi = body_accel_.z();
        const Eigen::Vector3d a_cog(body_accel_.x() - xi * p.cog_m.y() - wz * wz * p.cog_m.x(),
                                    body_accel_.y() + xi * p.cog_m.x() - wz * wz * p.cog_m.y(), xi);
        Eigen::Vector3d drive, load;
        wheelForces(*model_, a_cog, drive, load);
        for (int i = 0; i < 3; ++i)
          if ((mask >> i) & 1u && load(i) > 0.0) {
            episode_mu_sum_ += std::abs(drive(i)) / load(i);
            ++episode_mu_count_;
          }
        if (episode_mu_count_ > 0) {
          last_episode_mu_ = episode_mu_sum_ / episode_mu_count_;
          estimate_ = std::min(settings_.friction_coefficient, std::max(config_.min_friction, last_episode_mu_));
        }
      }
      if (clear_s_ >= config_.slip_release_s - 1e-9) {
        slip_active_ = false;
      } else if (episode_s_ > config_.slip_max_duration_s) {
        // Never released: the filter's error, not the floor's. Forget what it taught.
        slip_active_ = false;
        estimate_ = estimate_before_episode_;
        ++status_.episodes_discarded;
        resetFilter(encoder_twist_);
        still_learnt_s_ = moving_learnt_s_ = consistent_s_ = 0.0;
        armed_ = false;
        candidate_ = false;
        candidate_s_ = 0.0;
      }
    }
    if (!slip_active_)
      estimate_ = std::min(settings_.friction_coefficient, estimate_ + settings_.friction_recovery_rate_per_s * dt);
  }
  if (status_.imu == ImuState::kNone) estimate_ = settings_.friction_coefficient;
  // kStale: μ̂ is kept (no recovery): with no IMU nothing says the floor got better.

  status_.friction_configured = settings_.friction_coefficient;
  status_.friction_estimate = estimate_;
  status_.friction_in_use = settings_.friction_estimation
                                ? std::min(settings_.friction_coefficient, std::max(config_.min_friction, estimate_))
                                : settings_.friction_coefficient;
  status_.slip_detected = slip_active_;
  status_.armed = armed_;
  status_.slipping_wheels = slip_active_ ? mask : 0;
}

}  // namespace estimation
}  // namespace kiwi_controller

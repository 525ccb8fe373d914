// The slip detector, friction estimate and bias tracking on exact synthetic motion with the
// noise of a MEMS IMU (imu_synth.hpp) and of the encoders.
#include "kiwi_controller/estimation/slip_estimator.hpp"
#include "estimation/imu_synth.hpp"
#include "support/ethon.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <thread>

namespace kiwi_test {
namespace {

using namespace kiwi_controller;
using namespace kiwi_controller::estimation;

constexpr double kImuDt = 0.005;    // 200 Hz
constexpr double kCycleDt = 0.01;   // 100 Hz loop
const Eigen::Vector3d kImuPosition(0.12, -0.05, 0.25);

/// The tests that start moving at once, with an unbiased accelerometer: armed after 0.5 s.
EstimatorConfig quickArm() {
  EstimatorConfig c;
  c.moving_warmup_s = 0.5;
  c.consistent_arm_s = 0.5;
  return c;
}

FrictionSettings ethonFriction(double recovery = 0.02) {
  FrictionSettings s;
  s.friction_coefficient = 0.26;
  s.friction_safety = 0.58;
  s.friction_recovery_rate_per_s = recovery;
  return s;
}

/// A motion: the true twist and its rate at t, and each wheel's slip speed (rim − J·twist).
struct Motion {
  std::function<void(double t, Twist& twist, Twist& rate)> body;
  std::function<Eigen::Vector3d(double t)> slip = [](double) { return Eigen::Vector3d::Zero(); };
};

/// Runs the estimator over `motion` from t0 to t1: IMU at 200 Hz, updates at 100 Hz with the
/// encoders' twist (the rims' forward kinematics, rim noise `rim_sigma`, 5 ms late: the
/// amplifiers' velocity estimate). `each` is called after every update.
class SynthRun {
 public:
  SynthRun(const RobotModel& model, const ImuNoise& noise, const FrictionSettings& friction = ethonFriction(),
      const EstimatorConfig& config = quickArm())
      : model_(model), noise_(noise), est(model, config, friction) {}

  void run(const Motion& m, double t0, double t1, const std::function<void(double)>& each = {}, bool imu = true) {
    std::normal_distribution<double> n(0.0, 1.0);
    for (long k = std::lround(t0 / kImuDt); k * kImuDt < t1 - 1e-12; ++k) {
      const double t = k * kImuDt;
      Twist tw, rate;
      m.body(t, tw, rate);
      if (imu) est.addSample(imuAt(t, tw, rate.z(), originAccel(tw, rate), kImuPosition, noise_, rng), t);
      if (k % 2 == 1) {
        Twist late, late_rate;
        m.body(t - 0.005, late, late_rate);
        WheelVector rim(3);
        inverseKinematics(model_, late, rim);
        const Eigen::Vector3d s = m.slip(t - 0.005);
        for (int i = 0; i < 3; ++i) rim(i) += s(i) + rim_sigma * n(rng);
        est.update(t, forwardKinematics(model_, rim), true);
        if (each) each(t);
      }
    }
  }

  const RobotModel& model_;
  ImuNoise noise_;
  SlipEstimator est;
  std::mt19937_64 rng{7};
  double rim_sigma = 0.002;
};

/// A varied drive: speeds up to ~0.6 m/s and 1 rad/s, accelerations up to ~0.7 m/s².
void varied(double t, Twist& tw, Twist& rate) {
  tw = {0.5 * std::sin(0.7 * t) + 0.1 * std::sin(2.3 * t), 0.4 * std::cos(0.9 * t), 0.8 * std::sin(0.5 * t + 1.0)};
  rate = {0.35 * std::cos(0.7 * t) + 0.23 * std::cos(2.3 * t), -0.36 * std::sin(0.9 * t), 0.4 * std::cos(0.5 * t + 1.0)};
}

void cruise(double, Twist& tw, Twist& rate) {
  tw = {0.5, 0.0, 0.0};
  rate.setZero();
}

TEST(SlipEstimator, NoFalseAlarmInAnHourOfNoisyDriving) {
  const RobotModel model = ethonModel();
  ImuNoise noise;
  noise.gyro_bias_radps = {0.002, -0.003, 0.004};  // ±0.5 °/s class, not learnt while driving
  noise.accel_bias_mps2 = {0.05, -0.04, 0.1};      // 5 mg: the filter learns x, y
  SynthRun r(model, noise);
  double lowered_s = 0.0, max_slip_mps = 0.0;
  // The robot boots still (2 s: the filter learns the accelerometer's bias), then drives.
  r.run({[](double t, Twist& tw, Twist& rate) {
          if (t < 2.0) {
            tw.setZero();
            rate.setZero();
            return;
          }
          // Faded in over 5 s (smoothstep g): twist g·v, rate g'·v + g·v'.
          const double x = std::min(1.0, (t - 2.0) / 5.0);
          const double g = x * x * (3.0 - 2.0 * x), dg = t - 2.0 < 5.0 ? 6.0 * x * (1.0 - x) / 5.0 : 0.0;
          Twist v, dv;
          varied(t - 2.0, v, dv);
          tw = g * v;
          rate = dg * v + g * dv;
        }},
        0.0, 3602.0, [&](double) {
    if (r.est.frictionInUse() < 0.26) lowered_s += kCycleDt;
    if (r.est.status().imu == ImuState::kOk && r.est.status().samples_used > 10)
      max_slip_mps = std::max(max_slip_mps, r.est.slipSpeeds_mps().cwiseAbs().maxCoeff());
  });
  std::printf("[ measured ] 1 h at 200 Hz, no slip: %llu false detections, limits lowered %.2f s, "
              "largest |s_i| %.4f m/s (threshold %.3f)\n",
              static_cast<unsigned long long>(r.est.status().detections), lowered_s, max_slip_mps,
              r.est.config().slip_speed_threshold_mps);
  EXPECT_EQ(r.est.status().detections, 0u);
  EXPECT_EQ(lowered_s, 0.0);
  EXPECT_LT(max_slip_mps, 0.6 * r.est.config().slip_speed_threshold_mps);
  EXPECT_EQ(r.est.status().samples_used, 720400u);
  EXPECT_EQ(r.est.status().samples_refused, 0u);
  EXPECT_NEAR(r.est.accelBias_mps2().x(), 0.05, 0.01);
  EXPECT_NEAR(r.est.accelBias_mps2().y(), -0.04, 0.01);
}

// A wheel spins up (slip speed rising at 3 m/s², a wheel breaking loose under a torque
// surplus) while the body keeps cruising: detected within threshold/rate + persistence +
// one cycle, the right wheel named.
TEST(SlipEstimator, DetectsASpinningWheelAndNamesIt) {
  const RobotModel model = ethonModel();
  for (int wheel = 0; wheel < 3; ++wheel) {
    SynthRun r(model, ImuNoise{});
    const double t_slip = 2.0;
    Motion m{cruise};
    m.slip = [&](double t) {
      Eigen::Vector3d s = Eigen::Vector3d::Zero();
      if (t > t_slip) s(wheel) = 3.0 * (t - t_slip);
      return s;
    };
    double detected_at = -1.0;
    std::uint8_t wheels = 0;
    r.run(m, 0.0, 3.0, [&](double t) {
      if (detected_at < 0.0 && r.est.status().slip_detected) {
        detected_at = t;
        wheels = r.est.status().slipping_wheels;
      }
    });
    const double delay = detected_at - t_slip;
    std::printf("[ measured ] wheel %d spinning up at 3 m/s^2: detected after %.3f s, wheels 0x%x\n", wheel, delay,
                wheels);
    ASSERT_GT(detected_at, 0.0);
    // threshold / 3 m/s² to the threshold (0.03 m/s: 10 ms), + 5 ms encoder lag, + 20 ms
    // persistence, + one cycle.
    const double to_threshold_s = r.est.config().slip_speed_threshold_mps / 3.0;
    EXPECT_LE(delay, to_threshold_s + 0.005 + 0.02 + 0.011);
    EXPECT_GE(delay, to_threshold_s + 0.02 - 0.011);
    EXPECT_EQ(wheels, 1u << wheel);
    EXPECT_EQ(r.est.status().detections, 1u);
    EXPECT_TRUE(r.est.odometryAided());
  }
}

// At a slip, μ̂ = |F_i| / N_i of the slipping wheel from the IMU's acceleration; afterwards μ̂
// climbs back at the configured rate, capped at the configured μ.
/// The friction slips are measured on: cruising at 0.3 m/s (from rest with a 1 s ramp at
/// ramp_from_s when ≥ 0), then +x at 0.6 m/s² for 0.5 s from slip_from_s while wheel 0 (the
/// one along x) slips, its slip speed growing at 3 m/s² up to 0.3 m/s.
constexpr double kSlipAccel = 0.6;
Motion accelerateWithWheel0Slipping(double slip_from_s, double ramp_from_s = -1.0) {
  Motion m;
  m.body = [=](double t, Twist& tw, Twist& rate) {
    const double cruise = ramp_from_s < 0.0 ? 0.3 : 0.3 * std::min(std::max(t - ramp_from_s, 0.0), 1.0);
    const double ta = std::min(std::max(t - slip_from_s, 0.0), 0.5);
    tw = {cruise + kSlipAccel * ta, 0.0, 0.0};
    const bool ramping = ramp_from_s >= 0.0 && t > ramp_from_s && t < ramp_from_s + 1.0;
    const bool slipping = t > slip_from_s && t < slip_from_s + 0.5;
    rate = ramping ? Twist(0.3, 0.0, 0.0) : slipping ? Twist(kSlipAccel, 0.0, 0.0) : Twist::Zero();
  };
  m.slip = [=](double t) {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    if (t > slip_from_s && t < slip_from_s + 0.5) s(0) = std::min(0.3, 3.0 * (t - slip_from_s));
    return s;
  };
  return m;
}

/// |F|/N of wheel 0 in that slip: what μ̂ should be.
double slippingWheelFriction(const RobotModel& model) {
  Eigen::Vector3d drive, load;
  wheelForces(model, cogAcceleration(model, Twist(0.3, 0.0, 0.0), Twist(kSlipAccel, 0.0, 0.0)), drive, load);
  return std::abs(drive(0)) / load(0);
}

TEST(SlipEstimator, FrictionFromTheTransmittedForceThenRecovery) {
  const RobotModel model = ethonModel();
  // The body accelerates along +x at 0.6 m/s² from 1 s while wheel 0 (the one along x) slips.
  const double expected = slippingWheelFriction(model);
  SynthRun r(model, ImuNoise{}, ethonFriction(0.02));
  const Motion m = accelerateWithWheel0Slipping(1.0);
  double mu_during = 0.0;
  r.run(m, 0.0, 1.45, [&](double) { mu_during = r.est.status().friction_estimate; });
  std::printf("[ measured ] mu_hat during the slip %.4f, |F|/N of the slipping wheel %.4f\n", mu_during, expected);
  EXPECT_TRUE(r.est.status().slip_detected);
  EXPECT_EQ(r.est.status().slipping_wheels, 1u);
  EXPECT_NEAR(mu_during, expected, 0.03 * expected);
  EXPECT_NEAR(r.est.frictionInUse(), mu_during, 1e-12);
  // The slip ends at 1.5 s; released after slip_release_s, then +0.02/s.
  double released_at = -1.0, mu_released = 0.0;
  r.run(m, 1.45, 4.0, [&](double t) {
    if (released_at < 0.0 && !r.est.status().slip_detected) {
      released_at = t;
      mu_released = r.est.status().friction_estimate;
    }
  });
  ASSERT_GT(released_at, 1.5);
  EXPECT_LE(released_at, 1.5 + 0.1 + 0.02 + 0.011);
  const double expect_now = std::min(0.26, mu_released + 0.02 * (4.0 - kImuDt - released_at));
  EXPECT_NEAR(r.est.status().friction_estimate, expect_now, 1e-9);
  EXPECT_NEAR(r.est.frictionInUse(), expect_now, 1e-9);
  // Up to the configured μ, never beyond.
  r.run({cruise}, 4.0, 20.0);
  EXPECT_DOUBLE_EQ(r.est.frictionInUse(), 0.26);
}

// The same slip after a start-up with an accelerometer turn-on offset of 20 mg class (the
// filter learns it while the robot stands still): μ̂ comes from the acceleration less that
// bias. Taken with the bias, 0.2 m/s² on 0.6 m/s² put μ̂ a third off.
TEST(SlipEstimator, FrictionFromTheTransmittedForceLessTheLearntAccelerometerBias) {
  const RobotModel model = ethonModel();
  const double expected = slippingWheelFriction(model);
  ImuNoise noise;
  noise.accel_bias_mps2 = {0.2, -0.15, 0.1};
  SynthRun r(model, noise, ethonFriction(0.02), EstimatorConfig{});
  // Still 3 s (learns the bias), up to 0.3 m/s in 1 s, cruise, accelerate at 0.6 m/s² from
  // 7 s with wheel 0 slipping.
  const Motion m = accelerateWithWheel0Slipping(7.0, 3.0);
  double mu_during = 0.0;
  r.run(m, 0.0, 7.45, [&](double) { mu_during = r.est.status().friction_estimate; });
  std::printf("[ measured ] learnt accelerometer bias (%.4f, %.4f) m/s^2; mu_hat during the slip %.4f, |F|/N %.4f\n",
              r.est.accelBias_mps2().x(), r.est.accelBias_mps2().y(), mu_during, expected);
  EXPECT_NEAR(r.est.accelBias_mps2().x(), 0.2, 0.01);
  EXPECT_NEAR(r.est.accelBias_mps2().y(), -0.15, 0.01);
  EXPECT_TRUE(r.est.status().slip_detected);
  EXPECT_EQ(r.est.status().slipping_wheels, 1u);
  EXPECT_NEAR(mu_during, expected, 0.05 * expected);
}

TEST(SlipEstimator, EstimationOffUsesTheConfiguredFrictionAndFloorHolds) {
  const RobotModel model = ethonModel();
  FrictionSettings off = ethonFriction();
  off.friction_estimation = false;
  SynthRun r(model, ImuNoise{}, off);
  Motion m{cruise};
  m.slip = [](double t) { return Eigen::Vector3d(t > 1.0 ? 0.5 : 0.0, 0.0, 0.0); };
  r.run(m, 0.0, 1.5);
  EXPECT_TRUE(r.est.status().slip_detected);  // still seen and reported
  EXPECT_DOUBLE_EQ(r.est.frictionInUse(), 0.26);
  // The body does not accelerate: |F|/N = 0, but μ̂ stops at the floor.
  EXPECT_DOUBLE_EQ(r.est.status().friction_estimate, r.est.config().min_friction);
  FrictionSettings on = off;
  on.friction_estimation = true;
  r.est.setSettings(on);
  EXPECT_DOUBLE_EQ(r.est.frictionInUse(), 0.02);
}

TEST(SlipEstimator, GyroBiasLearntWhileStill) {
  const RobotModel model = ethonModel();
  ImuNoise noise;
  noise.gyro_bias_radps = {0.01, -0.02, 0.015};
  SynthRun r(model, noise);
  r.run({[](double, Twist& tw, Twist& rate) { tw.setZero(), rate.setZero(); }}, 0.0, 15.0);
  // τ = 2 s: after 15 s e^-7.5 = 0.06 % of the bias remains, plus the noise's average.
  EXPECT_NEAR(r.est.gyroBias_radps().x(), 0.01, 2e-4);
  EXPECT_NEAR(r.est.gyroBias_radps().y(), -0.02, 2e-4);
  EXPECT_NEAR(r.est.gyroBias_radps().z(), 0.015, 2e-4);
  EXPECT_NEAR(r.est.imuTwist().z(), 0.0, 2e-3);
  // While driving the bias is held.
  r.run({cruise}, 15.0, 15.02);  // (the first cycle still saw the robot still)
  const Eigen::Vector3d held = r.est.gyroBias_radps();
  r.run({cruise}, 15.02, 17.0);
  EXPECT_EQ(r.est.gyroBias_radps(), held);
}

TEST(SlipEstimator, StaleImuIsEncoderOnlyAndKeepsTheEstimate) {
  const RobotModel model = ethonModel();
  SynthRun r(model, ImuNoise{});
  EXPECT_EQ(r.est.status().imu, ImuState::kNone);
  Motion m{cruise};
  m.slip = [](double t) { return Eigen::Vector3d(t > 1.0 && t < 1.3 ? 0.3 : 0.0, 0.0, 0.0); };
  r.run(m, 0.0, 1.2);
  ASSERT_TRUE(r.est.status().slip_detected);
  EXPECT_EQ(r.est.status().imu, ImuState::kOk);
  const double mu = r.est.frictionInUse();
  EXPECT_LT(mu, 0.26);
  // No more samples: stale after imu_timeout_s (judged on the loop's clock).
  double stale_at = -1.0;
  r.run(m, 1.2, 3.0, [&](double t) {
    if (stale_at < 0.0 && r.est.status().imu == ImuState::kStale) stale_at = t;
  }, /*imu=*/false);
  ASSERT_GT(stale_at, 0.0);
  EXPECT_GT(stale_at - 1.2, 0.05 - 0.011);
  EXPECT_LE(stale_at - 1.2, 0.05 + 0.011);
  EXPECT_FALSE(r.est.status().slip_detected);
  EXPECT_FALSE(r.est.odometryAided());
  EXPECT_DOUBLE_EQ(r.est.frictionInUse(), mu);  // kept, no recovery without an IMU
  // Samples again: ok, the filter restarts from the encoders, no slip, recovery resumes.
  r.run({cruise}, 3.0, 4.0);
  EXPECT_EQ(r.est.status().imu, ImuState::kOk);
  EXPECT_FALSE(r.est.status().slip_detected);
  EXPECT_GT(r.est.frictionInUse(), mu);
}

TEST(SlipEstimator, RefusesBadSamples) {
  const RobotModel model = ethonModel();
  SlipEstimator est(model, EstimatorConfig{}, ethonFriction());
  ImuSample s;
  s.stamp_s = 1.0;
  s.specific_force_mps2 = {0.0, 0.0, 9.81};
  EXPECT_EQ(est.addSample(s, 1.0), SampleVerdict::kUsed);
  ImuSample nan = s;
  nan.stamp_s = 1.005;
  nan.angular_velocity_radps.x() = std::nan("");
  EXPECT_EQ(est.addSample(nan, 1.005), SampleVerdict::kNotFinite);
  EXPECT_EQ(est.addSample(s, 1.005), SampleVerdict::kTimeNotIncreasing);  // frozen stamp
  ImuSample sat = s;
  sat.stamp_s = 1.01;
  sat.specific_force_mps2.x() = 160.0;
  EXPECT_EQ(est.addSample(sat, 1.01), SampleVerdict::kSaturated);
  est.countRefused(2);
  EXPECT_EQ(est.status().samples_used, 1u);
  EXPECT_EQ(est.status().samples_refused, 5u);
  // Only refused samples for longer than the timeout: stale.
  est.update(1.02, Twist::Zero(), true);
  EXPECT_EQ(est.status().imu, ImuState::kOk);
  est.update(1.06, Twist::Zero(), true);
  EXPECT_EQ(est.status().imu, ImuState::kStale);
}

TEST(SlipEstimator, Validation) {
  FrictionSettings s = ethonFriction();
  EXPECT_EQ(validateFrictionSettings(s), "");
  s.friction_coefficient = -1.0;
  EXPECT_EQ(validateFrictionSettings(s), "friction_coefficient: must be within (0, 2] (got -1)");
  s = ethonFriction();
  s.friction_safety = 1.5;
  EXPECT_EQ(validateFrictionSettings(s),
            "friction_safety: must be within (0, 1], the fraction of mu the limiter may use (got 1.5)");
  s = ethonFriction();
  s.friction_recovery_rate_per_s = std::nan("");
  EXPECT_EQ(validateFrictionSettings(s), "friction_recovery_rate_per_s: must be within [0, 10] 1/s (got nan)");
  EstimatorConfig c;
  EXPECT_EQ(validate(c), "");
  c.imu_timeout_s = 0.0;
  EXPECT_EQ(validate(c), "imu_timeout_s: must be > 0 s (got 0)");
}

TEST(ImuRing, FixedSizeCountsOverflowKeepsOrder) {
  ImuRing<4> ring;
  ImuSample s;
  for (int k = 0; k < 6; ++k) {
    s.stamp_s = k;
    EXPECT_EQ(ring.push(s), k < 4);
  }
  EXPECT_EQ(ring.overflows(), 2u);
  ImuSample out;
  for (int k = 0; k < 4; ++k) {
    ASSERT_TRUE(ring.pop(out));
    EXPECT_EQ(out.stamp_s, k);
  }
  EXPECT_FALSE(ring.pop(out));
}

}  // namespace
}  // namespace kiwi_test

namespace kiwi_test {
namespace {

// One producer thread, one consumer: every sample arrives once, in order, or is counted as
// an overflow.
TEST(ImuRing, ConcurrentProducerAndConsumerLoseNothingUncounted) {
  static ImuRing<64> ring;
  constexpr int kSamples = 200000;
  int accepted = 0;
  std::thread producer([&] {
    ImuSample s;
    for (int k = 0; k < kSamples; ++k) {
      s.stamp_s = k;
      s.angular_velocity_radps.z() = -k;
      accepted += ring.push(s) ? 1 : 0;
    }
  });
  int received = 0;
  double last = -1.0;
  bool ordered = true, intact = true;
  ImuSample out;
  for (;;) {
    if (ring.pop(out)) {
      ordered = ordered && out.stamp_s > last;
      intact = intact && out.angular_velocity_radps.z() == -out.stamp_s;
      last = out.stamp_s;
      ++received;
      continue;
    }
    if (received + static_cast<long>(ring.overflows()) >= kSamples) break;
    std::this_thread::yield();
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_TRUE(intact);
  EXPECT_EQ(received, accepted);
  EXPECT_EQ(static_cast<std::uint64_t>(received) + ring.overflows(), static_cast<std::uint64_t>(kSamples));
}

}  // namespace
}  // namespace kiwi_test

// The estimator in a loop on the simulator's plant (sim/plant.hpp): the limiter with the
// friction in use, feed-forward torques and a velocity loop per wheel, the plant's floor worse
// than the configured μ. IMU values are read from the plant's state and contact report
// (inertial CoG acceleration moved to the sensor) with the MEMS noise of imu_synth.hpp.
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/estimation/slip_estimator.hpp"
#include "kiwi_controller/sim/plant.hpp"
#include "estimation/imu_synth.hpp"
#include "sim/sim_test_util.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

namespace kiwi_test {
namespace {

using namespace kiwi_controller;
using namespace kiwi_controller::estimation;

constexpr double kPlantDt = 0.001;
const Eigen::Vector3d kImuPosition(0.1, 0.05, 0.3);

RobotModel withFriction(RobotParams p, double mu) {
  p.friction_coefficient = mu;
  return sim_test::buildModel(p);
}

struct LoopStats {
  double first_plant_slip_s = -1.0;
  double first_detection_s = -1.0;
  double slip_time_s = 0.0;          ///< time some plant wheel slipped
  double slip_distance_m = 0.0;      ///< distance driven while slipping
  std::uint8_t first_wheels = 0;
  std::uint8_t first_plant_wheels = 0;  ///< the plant's slipping wheels at its first slip
  double mu_after_first = 0.0;       ///< μ̂ at the end of the first slip episode
  double yaw_error_encoder = 0.0;    ///< |yaw − true| of encoder-only odometry
  double yaw_error_aided = 0.0;      ///< ... with the IMU twist where a wheel slips
};

/// The loop of DriveController (tracking tolerance, limiter, wheel references) with a
/// feed-forward + proportional wheel-torque loop standing in for the amplifiers.
class PlantLoop {
 public:
  PlantLoop(const RobotParams& robot, double true_mu, bool estimate, std::uint64_t seed = 3)
      : ctrl_(sim_test::buildModel(robot)),
        limit_(ctrl_),
        plant_(std::make_unique<sim::RigidBodyPlant>(withFriction(robot, true_mu), sim::PlantParams{})),
        est(ctrl_, EstimatorConfig{}, settings(robot, estimate)),
        workspace_(ctrl_),
        rng_(seed) {
    noise_.gyro_bias_radps = {0.002, -0.003, 0.004};
    noise_.accel_bias_mps2 = {0.05, -0.04, 0.1};
    input_.dt_s = 0.01;
  }
  static FrictionSettings settings(const RobotParams& robot, bool estimate) {
    FrictionSettings s;
    s.friction_coefficient = robot.friction_coefficient;
    s.friction_safety = robot.friction_safety;
    s.friction_recovery_rate_per_s = 0.02;
    s.friction_estimation = estimate;
    return s;
  }
  /// The floor under the robot changes (the plant keeps its state).
  void setTrueFriction(const RobotParams& robot, double mu) {
    const sim::PlantState s = plant_->state();
    plant_ = std::make_unique<sim::RigidBodyPlant>(withFriction(robot, mu), sim::PlantParams{});
    plant_->setState(s);
  }

  void run(double duration_s, const std::function<Twist(double)>& command, LoopStats& st) {
    const long steps = std::lround(duration_s / kPlantDt);
    for (long k = 0; k < steps; ++k, ++step_) {
      const double t = step_ * kPlantDt;
      if (step_ % 10 == 0) control(t, command(t), st);
      Eigen::Vector3d torque;
      const sim::PlantState& s = plant_->state();
      for (int i = 0; i < 3; ++i) {
        const double r = ctrl_.params.wheels[i].radius_m;
        torque(i) = feed_forward_(i) + kTorquePerSpeed * (refs_(i) - r * s.wheel_speed_rad_s(i));
      }
      plant_->step(kPlantDt, torque);
      const sim::ContactReport& c = plant_->contacts();
      const Twist& tw = plant_->state().twist;
      const bool slipping = c.slipping[0] || c.slipping[1] || c.slipping[2];
      if (slipping) {
        if (st.first_plant_slip_s < 0.0) {
          st.first_plant_slip_s = t;
          for (int i = 0; i < 3; ++i)
            if (c.slipping[i]) st.first_plant_wheels |= std::uint8_t(1u << i);
        }
        st.slip_time_s += kPlantDt;
        st.slip_distance_m += kPlantDt * tw.head<2>().norm();
      }
      true_yaw_ += kPlantDt * tw.z();
      if ((step_ + 1) % 5 == 0) {
        // The IMU: a_o = a_cog − ξ ẑ × c + ω² c at the origin, then moved to the sensor.
        const Eigen::Vector3d& a = c.cog_acceleration;
        const Eigen::Vector3d& cog = ctrl_.params.cog_m;
        const Eigen::Vector2d a_o(a.x() + a.z() * cog.y() + tw.z() * tw.z() * cog.x(),
                                  a.y() - a.z() * cog.x() + tw.z() * tw.z() * cog.y());
        est.addSample(imuAt(t + kPlantDt, tw, a.z(), a_o, kImuPosition, noise_, rng_), t + kPlantDt);
      }
    }
    st.yaw_error_encoder = std::abs(yaw_encoder_ - true_yaw_);
    st.yaw_error_aided = std::abs(yaw_aided_ - true_yaw_);
  }

  const sim::RigidBodyPlant& plant() const { return *plant_; }

 private:
  RobotModel ctrl_, limit_;
  std::unique_ptr<sim::RigidBodyPlant> plant_;

 public:
  SlipEstimator est;
  double lowered_s = 0.0;  ///< time the friction in use was below the configured μ

 private:
  static constexpr double kTorquePerSpeed = 5.0;  // [N m per m/s]: 100 N of rim force per m/s

  void control(double t, const Twist& cmd, LoopStats& st) {
    const sim::PlantState& s = plant_->state();
    WheelVector rim = WheelVector::Zero(3);
    for (int i = 0; i < 3; ++i) rim(i) = ctrl_.params.wheels[i].radius_m * s.wheel_speed_rad_s(i);
    const Twist enc = forwardKinematics(ctrl_, rim);
    est.update(t, enc, true);
    if (est.status().slip_detected && st.first_detection_s < 0.0) {
      st.first_detection_s = t;
      st.first_wheels = est.status().slipping_wheels;
    }
    if (st.first_detection_s >= 0.0 && !est.status().slip_detected && st.mu_after_first == 0.0)
      st.mu_after_first = est.status().friction_estimate;
    if (est.frictionInUse() < est.settings().friction_coefficient) lowered_s += 0.01;
    limit_.params.friction_coefficient = est.frictionInUse();
    // Odometry both ways (the pose's yaw).
    if (have_enc_) {
      yaw_encoder_ += 0.01 * enc.z();
      yaw_aided_ += 0.01 * (est.odometryAided() ? est.imuTwist().z() : enc.z());
    }
    have_enc_ = true;
    WheelVector dev = WheelVector::Zero(3);
    inverseKinematics(ctrl_, enc - last_limited_, dev);
    input_.measured_twist = dev.cwiseAbs().maxCoeff() > 0.05 ? enc : last_limited_;
    input_.requested_twist = cmd;
    limiterStep(limit_, input_, workspace_, output_);
    last_limited_ = output_.limited_twist;
    feed_forward_ = sim_test::torquesFor(ctrl_, plant_->params().wheel_inertia_kgm2, input_.measured_twist,
                                         output_.limited_accel);
    for (int i = 0; i < 3; ++i) refs_(i) = output_.wheel_speeds_mps(i);
  }

  LimiterWorkspace workspace_;
  LimiterInput input_;
  LimiterOutput output_;
  Twist last_limited_ = Twist::Zero();
  Eigen::Vector3d feed_forward_ = Eigen::Vector3d::Zero(), refs_ = Eigen::Vector3d::Zero();
  ImuNoise noise_;
  std::mt19937_64 rng_;
  long step_ = 0;
  double true_yaw_ = 0.0, yaw_encoder_ = 0.0, yaw_aided_ = 0.0;
  bool have_enc_ = false;
};

// Still 2 s at boot (the estimator arms: still_warmup_s 1.5 s), then forward.
Twist forward(double t) { return t < 2.0 ? Twist::Zero() : Twist(0.8, 0.0, 0.0); }

// Configured μ 0.26 (usable 0.15), the floor's 0.12: the first acceleration slips the wheel
// that drives along x; the detector names it, μ̂ lands near 0.12, the limits follow and the
// slip ends; back on a dry floor μ̂ recovers at the configured rate.
TEST(EstimationPlant, SlipOnAWorseFloorIsDetectedAndTheLimitsFollow) {
  const RobotParams robot = sim_test::ethonParams();
  PlantLoop on(robot, 0.12, true);
  LoopStats st;
  on.run(5.0, forward, st);
  const double delay = st.first_detection_s - st.first_plant_slip_s;
  std::printf("[ measured ] mu 0.12 floor, estimate on: first slip %.3f s (wheels 0x%x), detected %.3f s later "
              "(wheels 0x%x), slip time %.3f s, slipping distance %.3f m, mu_hat %.4f, yaw error "
              "encoder-only %.4f rad, IMU-aided %.4f rad, mu_hat at the end of the slip %.4f\n",
              st.first_plant_slip_s, st.first_plant_wheels, delay, st.first_wheels, st.slip_time_s,
              st.slip_distance_m, on.est.status().friction_estimate, st.yaw_error_encoder, st.yaw_error_aided,
              st.mu_after_first);
  ASSERT_GE(st.first_plant_slip_s, 2.0);
  ASSERT_GT(st.first_detection_s, 0.0);
  EXPECT_TRUE(st.first_plant_wheels & 1u);  // the wheel along x carries twice the others' force
  EXPECT_EQ(st.first_wheels, 1u);
  // The slip is marginal (the plan asks 0.15 of a 0.12 floor): the slip speed starts near
  // 0.04 m/s and grows slowly, so the threshold (0.05) sees it after ~0.08 s.
  EXPECT_LE(delay, 0.15);
  EXPECT_LE(st.slip_time_s, 0.15);
  EXPECT_NEAR(st.mu_after_first, 0.12, 0.15 * 0.12);
  EXPECT_EQ(on.est.status().detections, 1u);
  EXPECT_LT(st.yaw_error_aided, st.yaw_error_encoder);
  EXPECT_NEAR(on.plant().state().twist.x(), 0.8, 0.02);  // it got there, without slipping on
  // Recovery at 0.02/s from the end of the episode (released 0.1 s after the slip ended).
  EXPECT_NEAR(on.est.status().friction_estimate, st.mu_after_first + 0.02 * (5.0 - st.first_detection_s), 0.01);

  // The same floor with the estimate off: slips for the whole acceleration.
  PlantLoop off(robot, 0.12, false);
  LoopStats so;
  off.run(5.0, forward, so);
  std::printf("[ measured ] mu 0.12 floor, estimate off: slip time %.3f s, slipping distance %.3f m, yaw error "
              "encoder-only %.4f rad, IMU-aided %.4f rad (the detector runs, the limits do not follow)\n",
              so.slip_time_s, so.slip_distance_m, so.yaw_error_encoder, so.yaw_error_aided);
  EXPECT_GT(so.slip_time_s, 5.0 * st.slip_time_s);
  EXPECT_LT(so.yaw_error_aided, 0.2 * so.yaw_error_encoder);
  EXPECT_DOUBLE_EQ(off.est.frictionInUse(), 0.26);

  // Dry floor again: no slip, μ̂ back at 0.02/s.
  const double mu0 = on.est.status().friction_estimate;
  on.setTrueFriction(robot, 0.26);
  LoopStats dry;
  on.run(3.0, forward, dry);
  EXPECT_EQ(dry.slip_time_s, 0.0);
  EXPECT_NEAR(on.est.status().friction_estimate, std::min(0.26, mu0 + 0.02 * 3.0), 0.0021);
}

// No slip for a simulated hour of stop-and-go and turning on the configured floor with
// the IMU's noise and bias: no detection, the limits never lowered.
TEST(EstimationPlant, NoFalseAlarmOnTheConfiguredFloor) {
  const RobotParams robot = sim_test::ethonParams();
  PlantLoop loop(robot, robot.friction_coefficient, true);
  LoopStats st;
  loop.run(3600.0, [](double t) -> Twist {
    if (t < 1.0) return Twist(0.0, 0.0, 0.0);  // boots still
    const int phase = static_cast<int>(t / 3.0) % 4;
    switch (phase) {
      case 0: return Twist(0.6, 0.0, 0.0);
      case 1: return Twist(0.0, 0.4, 0.8);
      case 2: return Twist(-0.3, 0.2, -1.0);
      default: return Twist(0.0, 0.0, 0.0);
    }
  }, st);
  std::printf("[ measured ] 1 h on the configured floor: plant slip %.3f s, %llu detections, limits lowered %.2f s\n",
              st.slip_time_s, static_cast<unsigned long long>(loop.est.status().detections), loop.lowered_s);
  EXPECT_EQ(st.slip_time_s, 0.0);
  EXPECT_EQ(loop.est.status().detections, 0u);
  EXPECT_EQ(loop.lowered_s, 0.0);
}

}  // namespace
}  // namespace kiwi_test

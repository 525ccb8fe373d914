// Property tests over 10^5 random robots and states.
#include "kiwi_controller/core/limiter.hpp"
#include "test_robots.hpp"

#include <cmath>
#include <cstdio>

using namespace kiwi_test;

namespace {
constexpr int kCases = 100000;
}

TEST(Properties, ForwardInverseIsIdentity) {
  std::mt19937_64 rng(101);
  for (int k = 0; k < kCases; ++k) {
    const RobotModel model = buildOrDie(randomThreeWheelRobot(rng));
    const Twist q = randomTwist(rng, 2.0, model.base_radius_m);
    WheelVector speeds;
    inverseKinematics(model, q, speeds);
    ASSERT_LT((forwardKinematics(model, speeds) - q).norm(), 1e-9 * (1 + q.norm())) << k;
  }
}

TEST(Properties, LimiterOutputStaysInsideEverySet) {
  std::mt19937_64 rng(202);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int scaled = 0, projected = 0, torque_relaxed = 0, velocity_relaxed = 0;
  for (int k = 0; k < kCases; ++k) {
    const RobotModel model = buildOrDie(randomThreeWheelRobot(rng));
    LimiterWorkspace ws(model);
    // Measured twist inside φ_v (scaled into it when the random one is not).
    Twist measured = randomTwist(rng, 1.5 * model.rim_speed_limit_mps.minCoeff(), model.base_radius_m);
    measured *= std::min(1.0, castRay(ws.velocity_space, measured).scale) * u(rng);
    LimiterInput in;
    in.measured_twist = measured;
    in.requested_twist = u(rng) < 0.1 ? Twist::Zero() : randomTwist(rng, 3.0, model.base_radius_m);
    in.dt_s = u(rng) < 0.5 ? 0.01 : 0.001;
    LimiterOutput out;
    limiterStep(model, in, ws, out);
    ASSERT_TRUE(out.limited_twist.allFinite()) << k;

    // Velocity space: rim speeds within their limits, unless friction cannot keep the
    // robot inside φ_v this period (cornering too fast at the rim-speed limit): slip and
    // tip-over outrank the rim-speed limit.
    WheelVector speeds;
    inverseKinematics(model, out.limited_twist, speeds);
    if (!out.velocity_relaxed) {
      for (int i = 0; i < 3; ++i)
        ASSERT_LE(std::abs(speeds(i)), model.rim_speed_limit_mps(i) * (1 + 1e-9) + 1e-12) << k;
    } else {
      ++velocity_relaxed;
      ASSERT_FALSE(out.reserves.zero_accel_feasible) << k;
    }
    // Acceleration space at the measured twist: slip and tip-over always; torque unless no
    // rate satisfies it.
    HalfSpaceSet set;
    const AccelerationRows rows =
        buildAccelerationSpace(model, measured, model.params.usableFriction(), AccelerationSets{}, set);
    const double force_scale = model.params.mass_kg * model.params.gravity_mps2;
    ASSERT_LE(set.violation(out.limited_accel, rows.slip_begin, rows.tip_end), 1e-9 * force_scale) << k;
    if (!out.torque_relaxed) {
      ASSERT_LE(set.violation(out.limited_accel, rows.torque_begin, rows.torque_end), 1e-9 * force_scale) << k;
    }

    if (!out.projected) {
      // Never larger than requested; same direction.
      ++scaled;
      ASSERT_LE(out.limited_accel.norm(), out.requested_accel.norm() * (1 + 1e-12)) << k;
      if (out.limited_accel.norm() > 0) {
        ASSERT_NEAR(out.limited_accel.normalized().dot(out.requested_accel.normalized()), 1.0, 1e-9) << k;
      }
    } else {
      ++projected;
      torque_relaxed += out.torque_relaxed;
    }
  }
  // Both paths were exercised.
  EXPECT_GT(scaled, kCases / 2);
  EXPECT_GT(projected, 100);
  RecordProperty("projected", projected);
  RecordProperty("torque_relaxed", torque_relaxed);
  RecordProperty("velocity_relaxed", velocity_relaxed);
  std::printf("limiter paths over %d cases: scaled %d, projected %d (torque relaxed %d, velocity relaxed %d)\n",
              kCases, scaled, projected, torque_relaxed, velocity_relaxed);
}

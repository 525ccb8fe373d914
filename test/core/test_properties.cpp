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

// The dual active-set projection against the exhaustive enumeration: the same point (the
// projection is unique) and the same verdict on empty sets, over random polytopes around
// random targets and over the limiter's own combined sets (acceleration + velocity rows).
TEST(Properties, ActiveSetProjectionEqualsEnumeration) {
  std::mt19937_64 rng(303);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int projections = 0, empty = 0;
  auto compare = [&](const HalfSpaceSet& set, const Eigen::Vector3d& target, const Eigen::Vector3d& weights, int k) {
    Eigen::Vector3d fast, reference;
    const bool found_fast = projectOntoPolytope(set, target, weights, fast);
    const bool found_reference = projectOntoPolytopeByEnumeration(set, target, weights, reference);
    ASSERT_EQ(found_fast, found_reference) << k;
    if (!found_reference) {
      ++empty;
      return;
    }
    ++projections;
    const double scale = 1.0 + target.norm() + reference.norm();
    ASSERT_LT((fast - reference).norm(), 1e-7 * scale) << k << " fast " << fast.transpose() << " reference "
                                                      << reference.transpose();
    ASSERT_LE(set.violation(fast), 1e-8 * scale) << k;  // |n| ≤ √3 here
  };
  for (int k = 0; k < 20000; ++k) {
    HalfSpaceSet set;
    const int rows = 1 + static_cast<int>((u(rng) + 1.0) * 10.0);  // 1..21
    for (int j = 0; j < rows && j < HalfSpaceSet::kMaxRows; ++j) {
      Eigen::Vector3d n(u(rng), u(rng), u(rng));
      if (j % 7 == 6) n.z() = 0.0;  // rows parallel to an axis, as the velocity rows are
      set.add(n, 0.2 + u(rng), ConstraintKind::kNone, -1);  // mostly around the origin; some empty
    }
    const Eigen::Vector3d target = 3.0 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const Eigen::Vector3d weights(1.0, 1.0, 0.05 + std::abs(u(rng)));
    compare(set, target, weights, k);
  }
  for (int k = 0; k < 5000; ++k) {
    const RobotModel model = buildOrDie(randomThreeWheelRobot(rng));
    LimiterWorkspace ws(model);
    const Twist measured = randomTwist(rng, model.rim_speed_limit_mps.minCoeff(), model.base_radius_m);
    HalfSpaceSet set;
    buildAccelerationSpace(model, measured, model.params.usableFriction(), AccelerationSets{}, set);
    for (int j = 0; j < ws.velocity_space.size; ++j)
      set.add(ws.velocity_space.normal[j], (ws.velocity_space.offset[j] - ws.velocity_space.normal[j].dot(measured)) / 0.01,
              ConstraintKind::kNone, -1);
    const Twist request = randomTwist(rng, 50.0, model.base_radius_m);
    compare(set, request, Eigen::Vector3d(1.0, 1.0, model.base_radius_m), k);
  }
  std::printf("projection vs enumeration: %d projections, %d empty sets, all equal\n", projections, empty);
  EXPECT_GT(projections, 5000);
  EXPECT_GT(empty, 100);
}

#include "kiwi_controller/core/limiter.hpp"
#include "test_robots.hpp"

#include <cmath>

using namespace kiwi_test;

namespace {

struct Fixture {
  RobotModel model = buildOrDie(ethonParams());
  LimiterWorkspace workspace{model};
  LimiterOutput out;

  const LimiterOutput& step(const Twist& requested, const Twist& measured, double dt = 0.01) {
    LimiterInput in;
    in.requested_twist = requested;
    in.measured_twist = measured;
    in.dt_s = dt;
    limiterStep(model, in, workspace, out);
    return out;
  }
  // Worst violation of the acceleration space at `measured`, in N.
  double accelerationViolation(const Twist& measured, const Twist& rate) {
    HalfSpaceSet set;
    buildAccelerationSpace(model, measured, model.params.usableFriction(), AccelerationSets{}, set);
    return set.violation(rate);
  }
};

}  // namespace

TEST(Limiter, FeasibleRequestPassesUnchanged) {
  Fixture f;
  const LimiterOutput& out = f.step(Twist(0.205, 0.0, 0.0), Twist(0.2, 0.0, 0.0));
  EXPECT_LT((out.limited_twist - Twist(0.205, 0, 0)).norm(), 1e-12);
  EXPECT_GT(out.reserves.sigma, 1.0);
  EXPECT_FALSE(out.projected);
  // Wheel references are J·twist: (v, −v/2, −v/2) for v along x (eq. 11).
  EXPECT_NEAR(out.wheel_speeds_mps(0), 0.205 + 0.3 * 0.0, 1e-9);
}

TEST(Limiter, LargeStepIsScaledAlongItsDirectionOntoTheBoundary) {
  Fixture f;
  const Twist measured(0.1, 0.1, 0.0), requested(0.6, -0.3, 0.5);
  const LimiterOutput& out = f.step(requested, measured);
  EXPECT_LT(out.reserves.sigma, 1.0);
  const Twist a = out.limited_accel, a_req = out.requested_accel;
  // Same direction, shorter by σ.
  EXPECT_NEAR(a.normalized().dot(a_req.normalized()), 1.0, 1e-12);
  EXPECT_NEAR(a.norm() / a_req.norm(), out.reserves.sigma, 1e-12);
  // On the boundary of φ_a: the worst row is exactly active.
  EXPECT_NEAR(f.accelerationViolation(measured, a), 0.0, 1e-9);
  EXPECT_LT((out.limited_twist - (measured + 0.01 * a)).norm(), 1e-15);
}

TEST(Limiter, RequestOutsideVelocitySpaceIsScaledByLambda) {
  Fixture f;
  // 3 m/s along x: λ = 1/3. From rest, many steps, the twist converges to (1, 0, 0).
  Twist measured = Twist::Zero();
  for (int k = 0; k < 2000; ++k) measured = f.step(Twist(3.0, 0.0, 0.0), measured).limited_twist;
  EXPECT_NEAR(f.out.reserves.lambda, 1.0 / 3.0, 1e-12);
  EXPECT_EQ(f.out.reserves.velocity_binding.kind, ConstraintKind::kRimSpeed);
  EXPECT_EQ(f.out.reserves.velocity_binding.wheel, 0);
  EXPECT_LT((measured - Twist(1.0, 0.0, 0.0)).norm(), 1e-9);
  EXPECT_LE(f.out.wheel_speeds_mps.cwiseAbs().maxCoeff(), 1.0 + 1e-12);
}

TEST(Limiter, StopBrakesWithTheLargestSafeDeceleration) {
  Fixture f;
  const Twist measured(0.8, 0.0, 0.0);
  const LimiterOutput& out = f.step(Twist::Zero(), measured);
  // The stop request (−80 m/s² in one period) is cut to the boundary along −x.
  EXPECT_NEAR(out.requested_accel.x(), -80.0, 1e-9);
  EXPECT_LT(out.limited_accel.x(), 0.0);
  EXPECT_NEAR(out.limited_accel.normalized().dot(Twist(-1, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(f.accelerationViolation(measured, out.limited_accel), 0.0, 1e-9);
  // A slow robot stops within one period: σ ≥ 1 and the twist reaches zero exactly.
  const LimiterOutput& slow = f.step(Twist::Zero(), Twist(0.001, 0.0, 0.0));
  EXPECT_GE(slow.reserves.sigma, 1.0);
  EXPECT_EQ(slow.limited_twist, Twist::Zero());
}

TEST(Limiter, CorneringTooFastProjectsOntoTheFrictionLimits) {
  Fixture f;
  // Holding 1 m/s on a 0.63 m radius needs 1.6 m/s² sideways, more than friction gives: the zero rate is
  // outside φ_a, so the limiter projects and the result satisfies slip and tip-over.
  const Twist measured(1.0, 0.0, 1.6);  // rim speeds (0.52, −0.98, −0.98): inside φ_v
  const LimiterOutput& out = f.step(measured, measured);
  EXPECT_FALSE(out.reserves.zero_accel_feasible);
  EXPECT_TRUE(out.projected);
  EXPECT_TRUE(out.limited_accel.allFinite());
  HalfSpaceSet set;
  const AccelerationRows rows =
      buildAccelerationSpace(f.model, measured, f.model.params.usableFriction(), AccelerationSets{}, set);
  EXPECT_LE(set.violation(out.limited_accel, rows.slip_begin, rows.tip_end), 1e-7);
  EXPECT_GT(out.limited_accel.norm(), 0.0);
}

TEST(Limiter, NonFiniteInputsGiveAFiniteSafeOutput) {
  Fixture f;
  const LimiterOutput& nan_out = f.step(Twist(NAN, 0.0, 0.0), Twist(0.5, 0.0, 0.0));
  EXPECT_TRUE(nan_out.limited_twist.allFinite());
  // Treated as a stop: it decelerates.
  EXPECT_LT(nan_out.limited_twist.x(), 0.5);
  const LimiterOutput& zero_dt = f.step(Twist(0.5, 0.0, 0.0), Twist::Zero(), 0.0);
  EXPECT_TRUE(zero_dt.limited_twist.allFinite());
}

TEST(Limiter, UnsustainableTurnIsScaledToOneTheRobotCanHold) {
  Fixture f;
  // Ask for 1 m/s on a 0.63 m radius from rest: the limiter approaches s·request, s the
  // turning reserve, and never leaves the set where holding the twist is feasible.
  const Twist request(1.0, 0.0, 1.6);
  Twist measured = Twist::Zero();
  for (int k = 0; k < 3000; ++k) {
    measured = f.step(request, measured).limited_twist;
    ASSERT_FALSE(f.out.projected) << k;
  }
  const double s = turningReserve(f.model, request, f.model.params.usableFriction());
  EXPECT_NEAR(f.out.reserves.lambda_turn, s, 1e-12);
  EXPECT_LT((measured - s * request).norm(), 1e-9);
}

TEST(Limiter, ExtraRowsAreKeptWithTheLimitsAndDroppedFirst) {
  Fixture f;
  const Twist measured(0.5, 0.2, 0.3);
  // No extra rows, an empty set: the same step as without.
  const Twist plain = f.step(Twist::Zero(), measured).limited_accel;
  HalfSpaceSet none;
  LimiterInput in;
  in.measured_twist = measured;
  in.requested_twist = Twist::Zero();
  in.dt_s = 0.01;
  in.extra_rows = &none;
  limiterStep(f.model, in, f.workspace, f.out);
  EXPECT_EQ(f.out.limited_accel, plain);
  EXPECT_FALSE(f.out.extra_relaxed);
  // Wheel 1 (drives along +x at (0, 0.3)) must brake at ≥ 0.9 m/s² at its rim, not past zero:
  // the plan keeps friction and tip-over and meets the row.
  const Eigen::Vector3d rim_row = f.model.inverse_jacobian.row(0).transpose();
  const double rim = rim_row.dot(measured);
  HalfSpaceSet ramp;
  ramp.add(rim_row, -0.9, ConstraintKind::kNone, 0);
  ramp.add(-rim_row, rim / 0.01, ConstraintKind::kNone, 0);
  in.extra_rows = &ramp;
  limiterStep(f.model, in, f.workspace, f.out);
  EXPECT_FALSE(f.out.extra_relaxed);
  EXPECT_LE(rim_row.dot(f.out.limited_accel), -0.9 + 1e-7);
  EXPECT_LE(f.accelerationViolation(measured, f.out.limited_accel), 1e-7);
  // A row no rate within friction can meet (ẋ ≤ −50 m/s²): dropped, the limits kept.
  HalfSpaceSet impossible;
  impossible.add(Eigen::Vector3d(1, 0, 0), -50.0, ConstraintKind::kNone, 0);
  in.extra_rows = &impossible;
  limiterStep(f.model, in, f.workspace, f.out);
  EXPECT_TRUE(f.out.extra_relaxed);
  EXPECT_TRUE(f.out.projected);
  EXPECT_LE(f.accelerationViolation(measured, f.out.limited_accel), 1e-7);
  EXPECT_GT(f.out.limited_accel.x(), -50.0);
}

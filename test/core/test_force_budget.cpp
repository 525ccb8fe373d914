// The wheels' force budget (core/force_budget.hpp): the clamp contains 0 and the plan, every
// combination of forces inside it keeps every wheel gripping at the clamp's μ, checked at
// the box's corners with loads from an independent Newton–Euler balance.
#include "kiwi_controller/core/force_budget.hpp"
#include "kiwi_controller/core/limiter.hpp"
#include "test_robots.hpp"

#include <Eigen/Dense>

#include <cmath>

using namespace kiwi_test;

namespace {

// Loads for given drive forces, without the model's matrices: the 6×6 balance of drive and
// load forces (F_x, F_y, F_z, torques about the CoG) as a function of the CoG acceleration
// is linear; its drive rows are solved for the acceleration, its load rows give the loads.
Eigen::Vector3d independentLoads(const RobotParams& p, const Eigen::Vector3d& drive_N) {
  const Eigen::Matrix<double, 6, 6> a = wrenchPerContactForce(p);
  // Unknowns: (a_x, a_y, ξ, F_load,1..3) with F_drive given.
  Eigen::Matrix<double, 6, 6> m = Eigen::Matrix<double, 6, 6>::Zero();
  m(0, 0) = -p.mass_kg;
  m(1, 1) = -p.mass_kg;
  m(5, 2) = -p.inertia_z_kgm2;
  m.block<6, 3>(0, 3) = a.block<6, 3>(0, 3);
  Eigen::Matrix<double, 6, 1> rhs = -a.block<6, 3>(0, 0) * drive_N;
  rhs(2) += p.mass_kg * p.gravity_mps2;
  return m.fullPivLu().solve(rhs).tail<3>();
}

// Largest of |F_i| − μ F_load,i and −F_load,i over the 8 corners of the clamp box (both are
// affine in the forces, so the corners are the worst case).
double worstCornerViolation(const RobotParams& p, const WheelForceBudget& b, double mu) {
  double worst = -kUnbounded;
  for (int corner = 0; corner < 8; ++corner) {
    Eigen::Vector3d f;
    for (int i = 0; i < 3; ++i) f(i) = (corner >> i) & 1 ? b.max_force_N(i) : b.min_force_N(i);
    const Eigen::Vector3d load = independentLoads(p, f);
    for (int i = 0; i < 3; ++i) worst = std::max({worst, std::abs(f(i)) - mu * load(i), -load(i)});
  }
  return worst;
}

}  // namespace

TEST(ForceBudget, LoadsFollowFromTheDriveForcesAlone) {
  std::mt19937_64 rng(5);
  for (int k = 0; k < 500; ++k) {
    const RobotParams p = randomThreeWheelRobot(rng);
    const RobotModel model = buildOrDie(p);
    const Eigen::Vector3d drive = 50.0 * Eigen::Vector3d::Random();
    const Eigen::Vector3d load = model.static_load_N + model.load_per_drive_force * drive;
    ASSERT_LT((load - independentLoads(p, drive)).norm(), 1e-8 * (1.0 + load.norm())) << k;
  }
}

TEST(ForceBudget, EveryForceInsideTheClampKeepsEveryWheelGripping) {
  std::mt19937_64 rng(17);
  int guaranteed = 0, plans = 0, usual_plans = 0;
  double least_headroom = kUnbounded;
  for (int k = 0; k < 3000; ++k) {
    const RobotParams p = randomThreeWheelRobot(rng);
    const RobotModel model = buildOrDie(p);
    LimiterWorkspace workspace(model);
    LimiterInput in;
    in.measured_twist = randomTwist(rng, 0.6 * model.rim_speed_limit_mps.minCoeff(), model.base_radius_m);
    in.requested_twist = randomTwist(rng, 1.5 * model.rim_speed_limit_mps.maxCoeff(), model.base_radius_m);
    LimiterOutput out;
    limiterStep(model, in, workspace, out);
    const double mu_clamp = 0.9 * p.friction_coefficient;
    WheelForceBudget b;
    wheelForceBudget(model, in.measured_twist, out.limited_accel, mu_clamp, b);
    for (int i = 0; i < 3; ++i) {
      ASSERT_LE(b.min_force_N(i), std::min(0.0, b.planned_force_N(i)) + 1e-12) << k;
      ASSERT_GE(b.max_force_N(i), std::max(0.0, b.planned_force_N(i)) - 1e-12) << k;
      // never above the clamp μ at the planned load itself
      if (b.guaranteed) {
        ASSERT_LE(b.max_force_N(i), mu_clamp * b.planned_load_N(i) + 1e-9) << k;
      }
    }
    ASSERT_GE(b.headroom_fraction, 0.0);
    const bool usual = !out.projected && !out.torque_relaxed && !out.velocity_relaxed && p.friction_safety < 0.65;
    if (usual) ++usual_plans;
    if (!b.guaranteed) continue;
    const double worst = worstCornerViolation(p, b, mu_clamp);
    ASSERT_LE(worst, 1e-8 * p.mass_kg * p.gravity_mps2) << k;
    // Largest of its kind: with headroom left, some corner touches the limit.
    if (b.headroom_fraction > 1e-9 && b.headroom_fraction < 1.0) {
      ASSERT_GT(worst, -1e-8 * p.mass_kg * p.gravity_mps2) << k;
    }
    ++guaranteed;
    // A plan the limiter kept inside the usable friction always leaves room to track.
    if (usual) {
      ++plans;
      least_headroom = std::min(least_headroom, b.headroom_fraction);
    }
  }
  std::printf("guaranteed %d of 3000, usual %d of %d, least headroom %g\n", guaranteed, plans, usual_plans, least_headroom);
  EXPECT_GT(guaranteed, 1500);
  EXPECT_GT(usual_plans, 500);
  // Random robots include tall, narrow ones with μ near 1, where even the hull of 0 and a
  // plan at 0.65 μ is not safe for every combination at 0.9 μ: 3 of 999 here.
  EXPECT_GE(plans, 0.99 * usual_plans);
  EXPECT_GT(least_headroom, 0.0);
}

TEST(ForceBudget, EthonAtTheIssuesSlipSampleLeavesRoomAboveThePlan) {
  // The soak's slipping cycle: measured twist (−0.63, 0.39, −0.09), the limiter's rate
  // (0.33, −0.67, −0.17) on the boundary of the usable space; wheel 3 plans 12.2 N.
  const RobotParams p = ethonParams();
  const RobotModel model = buildOrDie(p);
  WheelForceBudget b;
  const double mu_clamp = 0.9 * p.friction_coefficient;
  wheelForceBudget(model, Twist(-0.63, 0.39, -0.09), Twist(0.33, -0.67, -0.17), mu_clamp, b);
  ASSERT_TRUE(b.guaranteed);
  EXPECT_GT(b.headroom_fraction, 0.05);
  for (int i = 0; i < 3; ++i) {
    // the clamp stays below the true μ · planned load by at least the stated 10 %
    EXPECT_LE(std::max(b.max_force_N(i), -b.min_force_N(i)), 0.9 * p.friction_coefficient * b.planned_load_N(i) + 1e-9);
    EXPECT_GT(b.max_force_N(i) - std::max(0.0, b.planned_force_N(i)), 0.5) << "wheel " << i + 1;
  }
  EXPECT_LE(worstCornerViolation(p, b, mu_clamp), 1e-9);
}

TEST(ForceBudget, AtRestTheClampIsSymmetricAndPositive) {
  const RobotParams p = ethonParams();
  const RobotModel model = buildOrDie(p);
  WheelForceBudget b;
  wheelForceBudget(model, Twist::Zero(), Twist::Zero(), 0.9 * p.friction_coefficient, b);
  EXPECT_TRUE(b.guaranteed);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(b.planned_force_N(i), 0.0, 1e-12);
    EXPECT_NEAR(b.max_force_N(i), -b.min_force_N(i), 1e-9);
    EXPECT_GT(b.max_force_N(i), 0.2 * 0.9 * p.friction_coefficient * model.static_load_N(i));
  }
  EXPECT_NEAR(worstCornerViolation(p, b, 0.9 * p.friction_coefficient), 0.0, 1e-9);
}

TEST(ForceBudget, NonFiniteOrZeroFrictionGivesTheHull) {
  const RobotModel model = buildOrDie(ethonParams());
  WheelForceBudget b;
  wheelForceBudget(model, Twist::Zero(), Twist(1.0, 0.0, 0.0), 0.0, b);
  EXPECT_FALSE(b.guaranteed);
  EXPECT_EQ(b.headroom_fraction, 0.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(b.min_force_N(i), std::min(0.0, b.planned_force_N(i)));
    EXPECT_EQ(b.max_force_N(i), std::max(0.0, b.planned_force_N(i)));
  }
}

TEST(ForceBudget, EthonKeepsRoomToTrackOnEveryPlanInsideTheUsableFriction) {
  const RobotParams p = ethonParams();
  const RobotModel model = buildOrDie(p);
  LimiterWorkspace workspace(model);
  std::mt19937_64 rng(23);
  int usual = 0;
  double least_headroom = kUnbounded;
  for (int k = 0; k < 5000; ++k) {
    LimiterInput in;
    in.measured_twist = randomTwist(rng, 0.8, model.base_radius_m);
    in.requested_twist = randomTwist(rng, 2.0, model.base_radius_m);
    LimiterOutput out;
    limiterStep(model, in, workspace, out);
    if (out.projected || out.torque_relaxed || out.velocity_relaxed) continue;
    WheelForceBudget b;
    wheelForceBudget(model, in.measured_twist, out.limited_accel, 0.9 * p.friction_coefficient, b);
    ASSERT_TRUE(b.guaranteed) << k;
    ++usual;
    least_headroom = std::min(least_headroom, b.headroom_fraction);
  }
  std::printf("Ethon: %d plans, least headroom %.3f of 0.9 mu x load\n", usual, least_headroom);
  EXPECT_GT(usual, 2000);
  EXPECT_GT(least_headroom, 0.02);
}

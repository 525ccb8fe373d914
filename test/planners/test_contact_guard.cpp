// ContactGuard: the approach speed towards a point is cut to the stopping bound
// b = −aτ + √((aτ)² + 2ag) and no more; motion past or away from a point is left alone;
// at a corner of two walls the result is the nearest velocity keeping both (checked against
// a brute-force grid on random scenes); a robot driving at a wall under the guard, braking no
// harder than φ_a allows, stops short of footprint + clearance; bad parameters name the field.
#include "kiwi_controller/planners/contact_guard.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

namespace {

// φ_a as a box |v̇x|, |v̇y| ≤ ax, ay and |ξ| ≤ 10.
PlannerLimits boxLimits(double ax, double ay) {
  PlannerLimits l;
  const Eigen::Vector3d n[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const double b[6] = {ax, ax, ay, ay, 10.0, 10.0};
  for (int i = 0; i < 6; ++i) l.acceleration_space.add(n[i], b[i], ConstraintKind::kSlipForward, 0);
  l.velocity_space = l.acceleration_space;
  return l;
}

double bound(double a, double tau, double gap) { return -a * tau + std::sqrt(a * tau * a * tau + 2.0 * a * std::max(gap, 0.0)); }

}  // namespace

TEST(ContactGuard, BrakingRateIsTheFractionOfTheLeastLinearRate) {
  ContactGuardParams p;
  p.braking_fraction = 0.5;
  ContactGuard g(p);
  g.setLimits(boxLimits(2.0, 1.0));
  EXPECT_NEAR(g.brakingRateMps2(), 0.5, 1e-9);  // 0.5 × min(2, 1)
  g.setLimits(boxLimits(0.01, 0.01));
  EXPECT_NEAR(g.brakingRateMps2(), 0.05, 1e-12);  // the floor
}

TEST(ContactGuard, CutsTheApproachToTheStoppingBoundAndKeepsTheRest) {
  ContactGuardParams p;  // r 0.35, clearance 0.02, τ 0.1
  ContactGuard g(p);
  g.setLimits(boxLimits(2.0, 2.0));  // a = 1 m/s²
  const std::vector<Eigen::Vector2d> wall_ahead = {{0.87, 0.0}};  // gap 0.5 m
  const double b = bound(1.0, 0.1, 0.5);                          // 0.9050 m/s
  Twist q(1.5, 0.4, 0.3);
  EXPECT_TRUE(g.limit(wall_ahead, q));
  EXPECT_NEAR(q.x(), b, 1e-9);
  EXPECT_NEAR(q.y(), 0.4, 1e-9);  // sideways untouched
  EXPECT_NEAR(q.z(), 0.3, 1e-12); // rotation untouched (circular footprint)
  Twist slow(0.5, 0.0, 0.0);      // below the bound: unchanged
  EXPECT_FALSE(g.limit(wall_ahead, slow));
  EXPECT_DOUBLE_EQ(slow.x(), 0.5);
  Twist past(0.0, 1.0, 0.0);      // along the wall: unchanged
  EXPECT_FALSE(g.limit(wall_ahead, past));
  EXPECT_EQ(g.limitedCount(), 1);
}

TEST(ContactGuard, InsideTheClearanceItMayLeaveButNotApproach) {
  ContactGuard g(ContactGuardParams{});
  g.setLimits(boxLimits(2.0, 2.0));
  const std::vector<Eigen::Vector2d> jamb = {{0.0, 0.36}};  // 1 cm inside footprint + clearance
  Twist away(0.2, -0.3, 0.0);
  EXPECT_FALSE(g.limit(jamb, away));
  EXPECT_DOUBLE_EQ(away.y(), -0.3);
  Twist towards(0.4, 0.3, 0.0);
  EXPECT_TRUE(g.limit(jamb, towards));
  EXPECT_NEAR(towards.x(), 0.4, 1e-9);  // slides along the jamb
  EXPECT_NEAR(towards.y(), 0.0, 1e-9);
}

TEST(ContactGuard, AtACornerTheResultIsTheNearestVelocityKeepingEveryBound) {
  ContactGuard g(ContactGuardParams{});
  g.setLimits(boxLimits(2.0, 2.0));
  // Walls ahead (x) and to the left (y), both 0.1 m beyond the clearance.
  const std::vector<Eigen::Vector2d> corner = {{0.47, 0.0}, {0.0, 0.47}};
  const double b = bound(1.0, 0.1, 0.1);
  Twist q(1.0, 1.0, 0.0);
  EXPECT_TRUE(g.limit(corner, q));
  EXPECT_NEAR(q.x(), b, 1e-9);
  EXPECT_NEAR(q.y(), b, 1e-9);
}

TEST(ContactGuard, RandomScenesMatchABruteForceNearestVelocity) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ContactGuardParams p;
  ContactGuard g(p);
  g.setLimits(boxLimits(1.6, 2.4));
  const double a = g.brakingRateMps2();
  int limited = 0;
  for (int scene = 0; scene < 200; ++scene) {
    std::vector<Eigen::Vector2d> pts;
    for (int k = 0; k < 6; ++k) {
      const double range = 0.3 + 0.6 * std::abs(u(rng)), angle = M_PI * u(rng);
      pts.emplace_back(range * std::cos(angle), range * std::sin(angle));
    }
    const Twist q0(1.2 * u(rng), 1.2 * u(rng), u(rng));
    Twist q = q0;
    limited += g.limit(pts, q);
    auto keeps = [&](const Eigen::Vector2d& v, double tol) {
      for (const auto& pt : pts) {
        const double d = pt.norm();
        if (v.dot(pt / d) > bound(a, p.period_s, d - p.footprint_radius_m - p.clearance_m) + tol) return false;
      }
      return true;
    };
    const Eigen::Vector2d v(q.x(), q.y()), v0(q0.x(), q0.y());
    ASSERT_TRUE(keeps(v, 1e-7)) << "scene " << scene;
    EXPECT_LE(v.norm(), v0.norm() + 1e-9);
    EXPECT_DOUBLE_EQ(q.z(), q0.z());
    // No velocity on a 5 mm grid that keeps every bound is nearer to the command.
    double grid_best = 1e9;
    for (double x = -1.3; x <= 1.3; x += 0.005)
      for (double y = -1.3; y <= 1.3; y += 0.005)
        if (keeps(Eigen::Vector2d(x, y), 0.0)) grid_best = std::min(grid_best, (Eigen::Vector2d(x, y) - v0).norm());
    EXPECT_LE((v - v0).norm(), grid_best + 1e-9) << "scene " << scene;
  }
  EXPECT_GT(limited, 40);  // the scenes do exercise the cut
}

TEST(ContactGuard, ARobotDrivingAtAWallStopsShortOfIt) {
  // Each period the guard limits a 1.0 m/s command towards a wall 2 m ahead; the robot
  // follows the command with its rate limited to φ_a's (twice the guard's braking rate).
  ContactGuardParams p;
  ContactGuard g(p);
  const PlannerLimits limits = boxLimits(2.0, 2.0);
  g.setLimits(limits);
  double x = 0.0, v = 0.0;
  const double wall = 2.0, dt_sim = 0.001;
  double closest = 1e9;
  for (int period = 0; period < 100; ++period) {
    Twist q(1.0, 0.0, 0.0);
    g.limit({Eigen::Vector2d(wall - x, 0.0)}, q);
    for (int k = 0; k < 100; ++k) {  // τ = 0.1 s at 1 kHz
      const double dv = std::clamp(q.x() - v, -2.0 * dt_sim, 2.0 * dt_sim);
      v += dv;
      x += v * dt_sim;
      closest = std::min(closest, wall - x);
    }
  }
  EXPECT_GE(closest, p.footprint_radius_m + p.clearance_m - 1e-3);  // stopped short of 0.37 m
  EXPECT_LE(closest, p.footprint_radius_m + p.clearance_m + 0.05);  // and close to it
  EXPECT_LT(std::abs(v), 0.02);
}

TEST(ContactGuard, ValidateNamesTheField) {
  ContactGuardParams p;
  EXPECT_EQ(validate(p), "");
  p.braking_fraction = 0.0;
  EXPECT_EQ(validate(p), "braking_fraction: must be in (0, 1]");
  p = ContactGuardParams{};
  p.clearance_m = -0.01;
  EXPECT_EQ(validate(p), "clearance_m: must be >= 0");
  p = ContactGuardParams{};
  p.footprint_radius_m = 0.0;
  EXPECT_EQ(validate(p), "footprint_radius_m: must be > 0");
}

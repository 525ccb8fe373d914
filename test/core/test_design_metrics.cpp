#include "kiwi_controller/core/design_metrics.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/polytope.hpp"
#include "test_robots.hpp"

#include <cmath>

using namespace kiwi_test;

namespace {

HalfSpaceSet box(double a, double b, double c) {
  HalfSpaceSet set;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    n(k) = 1.0;
    const double half = k == 0 ? a : (k == 1 ? b : c);
    set.add(n, half, ConstraintKind::kNone, -1);
    set.add(-n, half, ConstraintKind::kNone, -1);
  }
  return set;
}

}  // namespace

TEST(Polytope, BoxVolumeAreaAndSphericity) {
  const Polytope cube = buildPolytope(box(1, 1, 1));
  ASSERT_TRUE(cube.bounded);
  EXPECT_EQ(cube.vertices.size(), 8u);
  EXPECT_EQ(cube.faces.size(), 6u);
  EXPECT_NEAR(cube.volume, 8.0, 1e-12);
  EXPECT_NEAR(cube.surface_area, 24.0, 1e-12);
  EXPECT_NEAR(sphericity(cube.volume, cube.surface_area), std::cbrt(M_PI / 6), 1e-12);
  const Polytope slab = buildPolytope(box(1, 2, 3), Eigen::Vector3d(1, 1, 0.5));  // → 2×4×3
  EXPECT_NEAR(slab.volume, 24.0, 1e-12);
  EXPECT_NEAR(slab.surface_area, 2 * (8 + 6 + 12), 1e-12);
}

TEST(Polytope, TetrahedronAndUnboundedSet) {
  HalfSpaceSet tetra;
  tetra.add(Eigen::Vector3d(-1, 0, 0), 0, ConstraintKind::kNone, -1);
  tetra.add(Eigen::Vector3d(0, -1, 0), 0, ConstraintKind::kNone, -1);
  tetra.add(Eigen::Vector3d(0, 0, -1), 0, ConstraintKind::kNone, -1);
  tetra.add(Eigen::Vector3d(1, 1, 1), 1, ConstraintKind::kNone, -1);
  const Polytope t = buildPolytope(tetra);
  EXPECT_NEAR(t.volume, 1.0 / 6, 1e-12);
  EXPECT_NEAR(t.surface_area, 1.5 + std::sqrt(3.0) / 2, 1e-12);
  HalfSpaceSet open = tetra;
  open.size = 3;
  open.add(Eigen::Vector3d(1, 0, 0), 1, ConstraintKind::kNone, -1);
  open.add(Eigen::Vector3d(0, 1, 0), 1, ConstraintKind::kNone, -1);
  EXPECT_FALSE(buildPolytope(open).bounded);
}

TEST(DesignMetrics, FlatSlipSpaceIsACube) {
  RobotParams p = ethonParams(true);
  p.cog_m.z() = 0.0;
  const RobotModel model = buildOrDie(p);
  const double scale = accelerationAngularScale(model);
  EXPECT_NEAR(scale, p.inertia_z_kgm2 / (std::sqrt(2.0) * p.mass_kg * 0.30), 1e-6 * scale);
  // Thesis 3, eq. (63): Ψ_f(0) = (π/6)^(1/3).
  EXPECT_NEAR(slipSphericity(model, scale), 0.8059959770, 1e-9);
  EXPECT_NEAR(velocityAngularScale(model), std::sqrt(2.0) * 0.30, 1e-6);
}

TEST(DesignMetrics, SphericityFallsBelowTheCubeWithHeight) {
  const RobotModel flat = buildOrDie([] { auto p = ethonParams(true); p.cog_m.z() = 0.0; return p; }());
  const double scale = accelerationAngularScale(flat);
  for (double h_over_r : {0.1, 0.5, 1.0, 2.0}) {
    RobotParams p = ethonParams(true);
    p.cog_m.z() = h_over_r * 0.30;
    EXPECT_LT(slipSphericity(buildOrDie(p), scale), std::cbrt(M_PI / 6) - 1e-6) << h_over_r;  // eq. (64)
  }
}

TEST(DesignMetrics, ExtremeAccelerationsMatchARaySweep) {
  const RobotModel model = buildOrDie(ethonParams());
  const ExtremeAcceleration e = extremeAccelerations(model);
  HalfSpaceSet set;
  buildAccelerationSpace(model, Twist::Zero(), model.params.usableFriction(), AccelerationSets{}, set);
  double lo = 1e300, hi = 0.0;
  for (int k = 0; k < 36000; ++k) {
    const double a = 2 * M_PI * k / 36000;
    const double t = castRay(set, Twist(std::cos(a), std::sin(a), 0)).scale;
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  // The sweep samples at 0.01°: it can only overestimate the minimum, underestimate the max.
  EXPECT_LE(e.min_mps2, lo + 1e-12);
  EXPECT_NEAR(e.min_mps2, lo, 1e-6);
  EXPECT_GE(e.max_mps2, hi - 1e-12);
  EXPECT_NEAR(e.max_mps2, hi, 1e-3);
  const double a = e.min_direction_deg * M_PI / 180;
  EXPECT_NEAR(castRay(set, Twist(std::cos(a), std::sin(a), 0)).scale, e.min_mps2, 1e-9);
}

TEST(DesignMetrics, BrakingAndClimbingFollowEquations56And57) {
  const RobotModel model = buildOrDie(ethonParams());
  const DesignReport r = designReport(model, 1.5);
  EXPECT_NEAR(r.braking_distance_m, 1.5 * 1.5 / (2 * r.accel.min_mps2), 1e-12);
  EXPECT_NEAR(std::tan(r.climb_angle_deg * M_PI / 180) * 9.81, r.accel.max_mps2, 1e-9);
}

TEST(Thesis1, MarginalAngleDistanceAndTravelTime) {
  const double alpha = thesis1MarginalAngle();
  EXPECT_NEAR(4 * std::sin(alpha / 2), std::sqrt(3.0) * alpha, 1e-12);
  EXPECT_NEAR(alpha, 1.8312, 5e-5);                        // eq. (20)
  EXPECT_NEAR(thesis1MarginalDistance(1.0), 6.343, 5e-4);  // eq. (21), in units of r
  EXPECT_NEAR(thesis1TravelTimeRatio(0.30, 1.0), 0.893, 5e-4);  // Ethon, 1 m (eqs. 22–24)
  EXPECT_NEAR(thesis1TravelTimeRatio(0.30, thesis1MarginalDistance(0.30)), 1.0, 1e-9);
  EXPECT_EQ(thesis1TravelTimeRatio(0.30, 2.5), 0.0);       // farther than 8r: no such arc
}

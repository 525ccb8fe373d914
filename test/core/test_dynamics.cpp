#include "kiwi_controller/core/limits.hpp"
#include "test_robots.hpp"

#include <Eigen/Dense>

#include <cmath>

using namespace kiwi_test;

namespace {

// Independent inverse dynamics: the 6×6 Newton–Euler balance written with 3D cross
// products, solved by LU. Unknowns (F_drive,1..3, F_load,1..3).
void sixBySixForces(const RobotParams& p, const Eigen::Vector3d& cog_accel, Eigen::Vector3d& drive,
                    Eigen::Vector3d& load) {
  const Eigen::Matrix<double, 6, 6> a = wrenchPerContactForce(p);
  Eigen::Matrix<double, 6, 1> rhs;
  rhs << p.mass_kg * cog_accel.x(), p.mass_kg * cog_accel.y(), p.mass_kg * p.gravity_mps2, 0.0, 0.0,
      p.inertia_z_kgm2 * cog_accel.z();
  const Eigen::Matrix<double, 6, 1> f = a.fullPivLu().solve(rhs);
  drive = f.head<3>();
  load = f.tail<3>();
}

}  // namespace

TEST(Dynamics, MatchesIndependentSixBySixBalance) {
  std::mt19937_64 rng(11);
  for (int k = 0; k < 2000; ++k) {
    const RobotParams p = randomThreeWheelRobot(rng);
    const RobotModel model = buildOrDie(p);
    const Eigen::Vector3d accel = randomTwist(rng, 3.0, model.base_radius_m);
    Eigen::Vector3d drive, load, drive_ref, load_ref;
    wheelForces(model, accel, drive, load);
    sixBySixForces(p, accel, drive_ref, load_ref);
    ASSERT_LT((drive - drive_ref).norm(), 1e-9 * (1 + drive_ref.norm())) << k;
    ASSERT_LT((load - load_ref).norm(), 1e-9 * (1 + load_ref.norm())) << k;
  }
}

TEST(Dynamics, LoadsAreThesisEquations31_33_35) {
  const RobotParams p = ethonParams(true);
  const RobotModel model = buildOrDie(p);
  const double r = 0.30, h = 0.35, m = p.mass_kg, s3 = std::sqrt(3.0);
  const Eigen::Vector3d accel(0.7, -1.1, 2.0);
  Eigen::Vector3d drive, load;
  wheelForces(model, accel, drive, load);
  const double fx = m * accel.x(), fy = m * accel.y(), fz = m * p.gravity_mps2;
  EXPECT_NEAR(load(0), -(2 * h * fy - r * fz) / (3 * r), 1e-9);                      // (31)
  EXPECT_NEAR(load(1), (h * fy + r * fz + s3 * h * fx) / (3 * r), 1e-9);              // (33)
  EXPECT_NEAR(load(2), s3 * (s3 * h * fy - 3 * h * fx + s3 * r * fz) / (9 * r), 1e-9);  // (35)
  EXPECT_NEAR(load.sum(), fz, 1e-9);
}

TEST(Dynamics, DriveForcesAgainstThesisEquations30_32_34) {
  const RobotParams p = ethonParams(true);
  const RobotModel model = buildOrDie(p);
  const double r = 0.30, m = p.mass_kg, s3 = std::sqrt(3.0);
  const Eigen::Vector3d accel(0.7, -1.1, 2.0);
  Eigen::Vector3d drive, load;
  wheelForces(model, accel, drive, load);
  const double fx = m * accel.x(), fy = m * accel.y(), tau = p.inertia_z_kgm2 * accel.z();
  EXPECT_NEAR(drive(0), -(tau - 2 * r * fx) / (3 * r), 1e-9);                            // (30)
  EXPECT_NEAR(drive(1), -s3 * (s3 * tau - 3 * r * fy + s3 * r * fx) / (9 * r), 1e-9);    // (32)
  // Eq. (34) as printed has the opposite sign of what the force directions (27) give:
  // F_3 along (−1/2, −√3/2) must supply F_x and τ with the same sign as wheel 2.
  EXPECT_NEAR(drive(2), -(tau + r * fx + s3 * r * fy) / (3 * r), 1e-9);
  EXPECT_NEAR(-drive(2), (tau + r * fx + s3 * r * fy) / (3 * r), 1e-9);  // = printed (34)
}

TEST(Dynamics, TurningTermsOfTheCogAcceleration) {
  const RobotModel model = buildOrDie(ethonParams());
  const double cx = -0.02, cy = 0.02;
  // Constant body twist (1, 0, 2): centripetal ω × v = (0, 2) plus −ω² c.
  const Eigen::Vector3d a = cogAcceleration(model, Twist(1.0, 0.0, 2.0), Twist::Zero());
  EXPECT_NEAR(a.x(), -4.0 * cx, 1e-12);
  EXPECT_NEAR(a.y(), 2.0 - 4.0 * cy, 1e-12);
  EXPECT_NEAR(a.z(), 0.0, 1e-12);
  // Angular acceleration about an offset CoG: ξ ẑ × c.
  const Eigen::Vector3d b = cogAcceleration(model, Twist::Zero(), Twist(0, 0, 3.0));
  EXPECT_NEAR(b.x(), -3.0 * cy, 1e-12);
  EXPECT_NEAR(b.y(), 3.0 * cx, 1e-12);
}

TEST(Dynamics, MotorForceRangeIsTheTorqueSpeedLine) {
  RobotParams p = ethonParams();
  p.motor.current_limit_A = 0.0;
  const RobotModel model = buildOrDie(p);
  double lo = 0, hi = 0;
  // At 1 m/s rim speed: Ω = 20 rad/s, back-EMF 4 V.
  motorForceRange(model, 0, 1.0, lo, hi);
  EXPECT_NEAR(hi, (24.0 - 4.0) * 0.2 / 1.5 / 0.05, 1e-9);   // eq. (44)
  EXPECT_NEAR(lo, (-24.0 - 4.0) * 0.2 / 1.5 / 0.05, 1e-9);
  const RobotModel limited = buildOrDie(ethonParams());        // 6 A limit: 1.2 N m → 24 N
  motorForceRange(limited, 0, 1.0, lo, hi);
  EXPECT_NEAR(hi, 24.0, 1e-9);
  EXPECT_NEAR(lo, -24.0, 1e-9);
}

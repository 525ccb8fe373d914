#include "kiwi_controller/core/limits.hpp"
#include "test_robots.hpp"

#include <cmath>

using namespace kiwi_test;

namespace {

RobotModel unitSpeedKiwi(double r) {
  RobotParams p = ethonParams(true);
  p.wheels = kiwiLayout(r, 90.0, 0.05, 1.0);
  return buildOrDie(p);
}

WheelVector rim(double a, double b, double c) {
  WheelVector v(3);
  v << a, b, c;
  return v;
}

}  // namespace

TEST(Kinematics, ForwardJacobianIsThesisEquation9) {
  const double r = 0.3;
  const RobotModel model = unitSpeedKiwi(r);
  Eigen::Matrix3d expected;
  expected << 2.0 / 3, -1.0 / 3, -1.0 / 3,  //
      0.0, std::sqrt(3.0) / 3, -std::sqrt(3.0) / 3,  //
      -1.0 / (3 * r), -1.0 / (3 * r), -1.0 / (3 * r);
  EXPECT_LT((Eigen::Matrix3d(model.forward_jacobian) - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Kinematics, ExtremeVelocitiesOfEquations10To12) {
  const double r = 0.3;
  const RobotModel model = unitSpeedKiwi(r);
  const Twist v10 = forwardKinematics(model, rim(0, 1, -1));
  const Twist v11 = forwardKinematics(model, rim(1, -0.5, -0.5));
  const Twist v12 = forwardKinematics(model, rim(1, -1, -1));
  EXPECT_LT((v10 - Twist(0, 2 * std::sqrt(3.0) / 3, 0)).norm(), 1e-12);
  EXPECT_NEAR(v10.y(), 1.1547, 5e-5);
  EXPECT_LT((v11 - Twist(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((v12 - Twist(4.0 / 3, 0, 1 / (3 * r))).norm(), 1e-12);
  // Eq. (13): Λ = (4/3) / (2√3/3) = 2√3/3.
  EXPECT_NEAR(v12.head<2>().norm() / v10.head<2>().norm(), 2 * std::sqrt(3.0) / 3, 1e-12);
  // Eq. (15): R = v/ω = 4r.
  EXPECT_NEAR(v12.x() / v12.z(), 4 * r, 1e-12);
}

TEST(Kinematics, VelocityReserveLandsOnTheBoundary) {
  const RobotModel model = unitSpeedKiwi(0.3);
  HalfSpaceSet velocity;
  buildVelocitySpace(model, velocity);
  // Eq. (11): 1 m/s along x drives wheel 1 at its limit: λ = 1.
  EXPECT_NEAR(castRay(velocity, Twist(1, 0, 0)).scale, 1.0, 1e-12);
  EXPECT_NEAR(castRay(velocity, Twist(0.5, 0, 0)).scale, 2.0, 1e-12);
  EXPECT_NEAR(castRay(velocity, Twist(0, 0.5, 0)).scale, 2 * std::sqrt(3.0) / 3 / 0.5, 1e-12);
  std::mt19937_64 rng(7);
  for (int k = 0; k < 1000; ++k) {
    const Twist q = randomTwist(rng, 2.0, 0.3);
    const RayResult ray = castRay(velocity, q);
    WheelVector speeds = WheelVector::Zero(kMaxWheels);  // all zeroed: else GCC 12 -Wmaybe-uninitialized
    inverseKinematics(model, ray.scale * q, speeds);
    EXPECT_NEAR(speeds.cwiseAbs().maxCoeff(), 1.0, 1e-9);
    ASSERT_EQ(velocity.tag[ray.binding_row].kind, ConstraintKind::kRimSpeed);
  }
}

TEST(Kinematics, NoLoadSpeedCapsTheRatedSpeed) {
  RobotParams p = ethonParams();
  p.motor.voltage_V = 2.0;  // no-load rim speed 0.05 · 2 / 0.2 = 0.5 m/s < 1 m/s
  const RobotModel model = buildOrDie(p);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(model.rim_speed_limit_mps(i), 0.5);
}

TEST(Kinematics, ForwardIsLeastSquaresForFourWheels) {
  RobotParams p = ethonParams(true);
  p.wheels.clear();
  for (int i = 0; i < 4; ++i) {
    const double a = M_PI / 4 + i * M_PI / 2;
    WheelParams w;
    w.contact_m = 0.25 * Eigen::Vector2d(std::cos(a), std::sin(a));
    w.drive_direction = Eigen::Vector2d(-std::sin(a), std::cos(a));
    w.radius_m = 0.05;
    w.max_rim_speed_mps = 1.0;
    p.wheels.push_back(w);
  }
  const RobotModel model = buildOrDie(p);
  EXPECT_FALSE(model.has_dynamics);
  const Twist q(0.3, -0.2, 0.7);
  WheelVector speeds = WheelVector::Zero(kMaxWheels);  // all zeroed: else GCC 12 -Wmaybe-uninitialized
  inverseKinematics(model, q, speeds);
  EXPECT_LT((forwardKinematics(model, speeds) - q).norm(), 1e-12);
  // Inconsistent rim speeds (one wheel slipping): the least-squares twist.
  speeds(0) += 0.1;
  const Twist ls = forwardKinematics(model, speeds);
  const Eigen::Matrix<double, 4, 3> j = model.inverse_jacobian;
  const Eigen::Vector3d normal_equations = j.transpose() * (j * ls - Eigen::Vector4d(speeds));
  EXPECT_LT(normal_equations.norm(), 1e-12);
}

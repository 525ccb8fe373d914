// The node's IMU input without a roscore (node/imu_input.hpp): every kind of bad sample is
// refused with its exact reason and a stable throttle key, a good one passes; the mount's
// rotation moves gyro and accelerometer into base_link's axes (a 90° yaw mount, an
// upside-down mount), the stamp onto the loop's clock.
#include "kiwi_controller/node/imu_input.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace kiwi_controller;
using namespace kiwi_controller::node;

namespace {

const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

// At rest on a level floor, sensor axes = base_link's.
ImuMessage atRest(double stamp_s) {
  ImuMessage m;
  m.stamp_s = stamp_s;
  m.angular_velocity_radps = Eigen::Vector3d(0.001, -0.002, 0.003);
  m.linear_acceleration_mps2 = Eigen::Vector3d(0.01, -0.02, kStandardGravity_mps2);
  return m;
}

void expectNear(const Eigen::Vector3d& got, const Eigen::Vector3d& want) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], 1e-12) << "axis " << i;
}

}  // namespace

TEST(ImuInput, DefaultsAreAMemsPartsFullScalesAndTheirRangesAreChecked) {
  const ImuInputConfig c;
  EXPECT_TRUE(c.use_imu);
  EXPECT_NEAR(c.gyro_range_radps, 34.906585039886593, 1e-12);  // 2000 °/s
  EXPECT_NEAR(c.accel_range_mps2, 156.9064, 1e-12);            // 16 g
  EXPECT_TRUE(validate(c).empty());

  ImuInputConfig bad;
  bad.gyro_range_radps = -1.0;
  bad.accel_range_mps2 = kNan;
  const std::vector<std::string> errors = validate(bad);
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(errors[0], "imu_gyro_range_radps: must be within 0.05..1000 rad/s (got -1)");
  EXPECT_EQ(errors[1], "imu_accel_range_mps2: must be within 4.90332..9806.65 m/s^2 (got nan)");
  bad.gyro_range_radps = 0.05;
  bad.accel_range_mps2 = 9806.65;
  EXPECT_TRUE(validate(bad).empty());
}

TEST(ImuInput, AGoodSequencePasses) {
  ImuValidator v{ImuInputConfig()};
  for (int k = 1; k <= 200; ++k) {
    const ImuVerdict verdict = v.check(atRest(100.0 + 0.005 * k));
    ASSERT_TRUE(verdict.ok()) << k << ": " << verdict.reason;
    EXPECT_EQ(verdict.reason, "");
  }
}

TEST(ImuInput, NanAndInfInEachFieldAreRefusedNamingTheAxis) {
  ImuValidator v{ImuInputConfig()};
  double stamp = 10.0;
  struct Case {
    bool gyro;
    int axis;
    double value;
    const char* reason;
  } cases[] = {
      {true, 0, kNan, "angular_velocity.x is nan"},      {true, 1, kInf, "angular_velocity.y is inf"},
      {true, 2, kNan, "angular_velocity.z is nan"},      {false, 0, -kInf, "linear_acceleration.x is -inf"},
      {false, 1, kNan, "linear_acceleration.y is nan"},  {false, 2, -kNan, "linear_acceleration.z is nan"},
  };
  for (const Case& c : cases) {
    ImuMessage m = atRest(stamp += 0.005);
    (c.gyro ? m.angular_velocity_radps : m.linear_acceleration_mps2)[c.axis] = c.value;
    const ImuVerdict verdict = v.check(m);
    EXPECT_EQ(verdict.problem, ImuProblem::kNotFinite) << c.reason;
    EXPECT_EQ(verdict.reason, c.reason);
    EXPECT_EQ(verdict.key, c.reason);
  }
  // The next good sample passes: a NaN leaves no trace.
  EXPECT_TRUE(v.check(atRest(stamp += 0.005)).ok());
}

TEST(ImuInput, FrozenAndBackwardStampsAreRefused) {
  ImuValidator v{ImuInputConfig()};
  ASSERT_TRUE(v.check(atRest(10.005)).ok());
  for (int k = 0; k < 3; ++k) {  // frozen: every repeat refused
    const ImuVerdict frozen = v.check(atRest(10.005));
    EXPECT_EQ(frozen.problem, ImuProblem::kStampNotIncreasing);
    EXPECT_EQ(frozen.reason, "header.stamp 10.005 s is not after the previous message's (10.005 s)");
    EXPECT_EQ(frozen.key, "header.stamp not increasing");
  }
  EXPECT_TRUE(v.check(atRest(10.010)).ok());
  // Back in time (a restarted publisher): that message refused, the next one after it passes.
  const ImuVerdict back = v.check(atRest(4.5));
  EXPECT_EQ(back.problem, ImuProblem::kStampNotIncreasing);
  EXPECT_EQ(back.reason, "header.stamp 4.5 s is not after the previous message's (10.01 s)");
  EXPECT_TRUE(v.check(atRest(4.505)).ok());
  // A stamp that was never set.
  const ImuVerdict unset = v.check(atRest(0.0));
  EXPECT_EQ(unset.problem, ImuProblem::kStampNotSet);
  EXPECT_EQ(unset.reason, "header.stamp is 0 (not set)");
  EXPECT_EQ(unset.key, "header.stamp not set");
}

TEST(ImuInput, ASaturatedAxisIsRefusedAtTheFullScale) {
  ImuInputConfig c;
  c.gyro_range_radps = 34.9065850398866;
  ImuValidator v(c);
  double stamp = 1.0;
  ImuMessage m = atRest(stamp += 0.005);
  m.angular_velocity_radps.y() = -34.9065850398866;  // exactly the full scale: clipped
  ImuVerdict verdict = v.check(m);
  EXPECT_EQ(verdict.problem, ImuProblem::kSaturated);
  EXPECT_EQ(verdict.reason, "angular_velocity.y is -34.9066 rad/s, at the full scale (imu_gyro_range_radps 34.9066)");
  EXPECT_EQ(verdict.key, "angular_velocity.y saturated");
  m = atRest(stamp += 0.005);
  m.angular_velocity_radps.y() = -34.9;  // just inside
  EXPECT_TRUE(v.check(m).ok());

  m = atRest(stamp += 0.005);
  m.linear_acceleration_mps2.z() = 16.0 * kStandardGravity_mps2;
  verdict = v.check(m);
  EXPECT_EQ(verdict.problem, ImuProblem::kSaturated);
  EXPECT_EQ(verdict.reason, "linear_acceleration.z is 156.906 m/s^2, at the full scale (imu_accel_range_mps2 156.906)");
  EXPECT_EQ(verdict.key, "linear_acceleration.z saturated");
  m = atRest(stamp += 0.005);
  m.linear_acceleration_mps2.x() = 156.9;
  EXPECT_TRUE(v.check(m).ok());

  // A narrower part: ±4 g, so a 5 g bump is clipped.
  c.accel_range_mps2 = 4.0 * kStandardGravity_mps2;
  ImuValidator narrow(c);
  m = atRest(2.0);
  m.linear_acceleration_mps2.x() = 5.0 * kStandardGravity_mps2;
  EXPECT_EQ(narrow.check(m).reason, "linear_acceleration.x is 49.0332 m/s^2, at the full scale (imu_accel_range_mps2 39.2266)");
}

TEST(ImuInput, AFieldTheMessageDoesNotProvideIsRefused) {
  ImuValidator v{ImuInputConfig()};
  ImuMessage m = atRest(1.0);
  m.angular_velocity_covariance0 = -1.0;
  ImuVerdict verdict = v.check(m);
  EXPECT_EQ(verdict.problem, ImuProblem::kNotProvided);
  EXPECT_EQ(verdict.reason, "angular_velocity_covariance[0] is -1 (no angular velocity in the message)");
  m = atRest(1.005);
  m.linear_acceleration_covariance0 = -1.0;
  verdict = v.check(m);
  EXPECT_EQ(verdict.problem, ImuProblem::kNotProvided);
  EXPECT_EQ(verdict.reason, "linear_acceleration_covariance[0] is -1 (no linear acceleration in the message)");
  m = atRest(1.010);
  m.angular_velocity_covariance0 = 1e-6;  // a real covariance
  EXPECT_TRUE(v.check(m).ok());
}

TEST(ImuInput, A90DegreeYawMountTurnsTheAxesIntoBaseLink) {
  // The sensor's x along base_link's y: base_link ← imu is a +90° yaw.
  ImuMount mount;
  mount.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  mount.position_m = Eigen::Vector3d(0.10, -0.05, 0.20);
  ASSERT_EQ(validateMount(mount), "");
  ImuMessage m;
  m.stamp_s = 100.0;
  m.angular_velocity_radps = Eigen::Vector3d(0.1, 0.2, 0.3);
  m.linear_acceleration_mps2 = Eigen::Vector3d(1.0, 2.0, 9.81);
  const estimation::ImuSample s = toBaseLink(m, mount, 5.5);
  EXPECT_DOUBLE_EQ(s.stamp_s, 105.5);
  expectNear(s.angular_velocity_radps, Eigen::Vector3d(-0.2, 0.1, 0.3));
  expectNear(s.specific_force_mps2, Eigen::Vector3d(-2.0, 1.0, 9.81));
  expectNear(s.sensor_position_m, Eigen::Vector3d(0.10, -0.05, 0.20));
}

TEST(ImuInput, AnUpsideDownMountReadsGravityUpInBaseLink) {
  // Mounted under the deck, turned over about its x axis (roll 180°).
  ImuMount mount;
  mount.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
  mount.position_m = Eigen::Vector3d(0.0, 0.0, 0.05);
  ImuMessage m;
  m.stamp_s = 7.0;
  m.angular_velocity_radps = Eigen::Vector3d(0.1, 0.2, 0.3);                  // its z points down
  m.linear_acceleration_mps2 = Eigen::Vector3d(0.5, 0.0, -kStandardGravity_mps2);  // at rest: −g on its z
  const estimation::ImuSample s = toBaseLink(m, mount, -2.0);
  EXPECT_DOUBLE_EQ(s.stamp_s, 5.0);
  expectNear(s.angular_velocity_radps, Eigen::Vector3d(0.1, -0.2, -0.3));  // its +z turn is a right turn
  expectNear(s.specific_force_mps2, Eigen::Vector3d(0.5, 0.0, kStandardGravity_mps2));
  expectNear(s.sensor_position_m, Eigen::Vector3d(0.0, 0.0, 0.05));
}

TEST(ImuInput, AMountThatIsNotARotationIsRefused) {
  ImuMount mount;
  mount.rotation = Eigen::Quaterniond(2.0, 0.0, 0.0, 0.0);
  EXPECT_EQ(validateMount(mount), "the rotation is not a unit quaternion (norm 2)");
  mount.rotation = Eigen::Quaterniond::Identity();
  mount.position_m.x() = kNan;
  EXPECT_EQ(validateMount(mount), "the transform is not finite");
}

TEST(ImuInput, AFrozenWallClockStampIsNamedWithAllItsDigits) {
  ImuValidator v{ImuInputConfig()};
  ASSERT_TRUE(v.check(atRest(1798130890.855110123)).ok());
  EXPECT_EQ(v.check(atRest(1798130890.855110123)).reason,
            "header.stamp 1798130890.855110168 s is not after the previous message's (1798130890.855110168 s)");
}

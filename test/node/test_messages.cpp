// The node's messages from a snapshot, without a roscore: frames, covariances, the
// quaternion of the yaw, wheel and joint fields, the limits with their half-space tags and
// max_speed_in_commanded_direction.
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/node/messages.hpp"
#include "support/ethon_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace kiwi_controller;
using namespace kiwi_controller::node;

namespace {

NodeParams frames() {
  NodeParams p;
  p.odom_frame = "odom_test";
  p.base_frame = "base_test";
  p.pose_covariance_diagonal = {{1, 2, 3, 4, 5, 6}};
  p.twist_covariance_diagonal = {{7, 8, 9, 10, 11, 12}};
  p.wheel_joints = {"j1", "j2", "j3"};
  return p;
}

}  // namespace

TEST(NodeMessages, YawQuaternionIsARotationAboutZ) {
  const geometry_msgs::Quaternion q = yawQuaternion(M_PI / 2);
  EXPECT_EQ(q.x, 0.0);
  EXPECT_EQ(q.y, 0.0);
  EXPECT_NEAR(q.z, std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q.w, std::sqrt(0.5), 1e-15);
  const geometry_msgs::Quaternion back = yawQuaternion(-M_PI / 3);
  EXPECT_NEAR(back.z, -0.5, 1e-15);
  EXPECT_NEAR(back.w, std::sqrt(3.0) / 2, 1e-15);
  EXPECT_NEAR(yawQuaternion(M_PI).w, 0.0, 1e-15);
  EXPECT_NEAR(yawQuaternion(M_PI).z, 1.0, 1e-15);
}

TEST(NodeMessages, OdometryAndItsTransform) {
  const NodeParams p = frames();
  nav_msgs::Odometry odom = odometryTemplate(p);
  EXPECT_EQ(odom.header.frame_id, "odom_test");
  EXPECT_EQ(odom.child_frame_id, "base_test");
  for (int i = 0; i < 36; ++i) {
    EXPECT_EQ(odom.pose.covariance[i], i % 7 == 0 ? 1.0 + i / 7 : 0.0) << i;
    EXPECT_EQ(odom.twist.covariance[i], i % 7 == 0 ? 7.0 + i / 7 : 0.0) << i;
  }
  master::Odometry o;
  o.x_m = 1.5;
  o.y_m = -0.25;
  o.yaw_rad = M_PI / 2;
  o.twist = Twist(0.3, 0.1, 0.2);
  const ros::Time stamp(12, 345);
  fillOdometry(o, stamp, odom);
  EXPECT_EQ(odom.header.stamp, stamp);
  EXPECT_EQ(odom.pose.pose.position.x, 1.5);
  EXPECT_EQ(odom.pose.pose.position.y, -0.25);
  EXPECT_EQ(odom.pose.pose.position.z, 0.0);
  EXPECT_NEAR(odom.pose.pose.orientation.z, std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(odom.pose.pose.orientation.w, std::sqrt(0.5), 1e-15);
  EXPECT_EQ(odom.twist.twist.linear.x, 0.3);
  EXPECT_EQ(odom.twist.twist.linear.y, 0.1);
  EXPECT_EQ(odom.twist.twist.angular.z, 0.2);
  EXPECT_EQ(odom.header.frame_id, "odom_test");  // the template's frames stay

  geometry_msgs::TransformStamped tf = transformTemplate(p);
  EXPECT_EQ(tf.header.frame_id, "odom_test");
  EXPECT_EQ(tf.child_frame_id, "base_test");
  EXPECT_EQ(tf.transform.rotation.w, 1.0);  // identity before the first fill
  fillTransform(o, stamp, tf);
  EXPECT_EQ(tf.header.stamp, stamp);
  EXPECT_EQ(tf.transform.translation.x, 1.5);
  EXPECT_EQ(tf.transform.translation.y, -0.25);
  EXPECT_EQ(tf.transform.translation.z, 0.0);
  EXPECT_EQ(tf.transform.rotation.z, odom.pose.pose.orientation.z);
  EXPECT_EQ(tf.transform.rotation.w, odom.pose.pose.orientation.w);
}

TEST(NodeMessages, WheelAndJointStatesPerWheel) {
  const RobotModel model = kiwi_test::ethonModel();
  NodeSnapshot s;
  s.wheel_count = 3;
  for (int i = 0; i < 3; ++i) {
    master::WheelFeedback& w = s.wheels[i];
    w.reference_rim_speed_mps = 0.1 * (i + 1);
    w.rim_speed_mps = 0.2 * (i + 1);
    w.position_rad = 3.0 + i;
    w.current_A = 1.5 + i;
    w.bus_voltage_V = 24.0 - i;
    w.statusword = static_cast<std::uint16_t>(0x0637 + i);
    w.fault_bits = static_cast<std::uint16_t>(i);
    w.nmt_state = 0x05;
  }
  s.result.force_budget_sent = true;
  s.result.force_budget.planned_force_N = Eigen::Vector3d(4.0, -2.0, 0.0);
  s.result.force_budget.min_force_N = Eigen::Vector3d(-3.0, -9.0, -5.0);
  s.result.force_budget.max_force_N = Eigen::Vector3d(11.0, 1.0, 5.0);
  const ros::Time stamp(3, 0);
  kiwi_controller::WheelStates wheels = wheelStatesTemplate(3);
  fillWheelStates(s, stamp, wheels);
  EXPECT_EQ(wheels.header.stamp, stamp);
  ASSERT_EQ(wheels.statusword.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(wheels.reference_velocity_mps[i], 0.1 * (i + 1));
    EXPECT_DOUBLE_EQ(wheels.measured_velocity_mps[i], 0.2 * (i + 1));
    EXPECT_EQ(wheels.position_rad[i], 3.0 + i);
    EXPECT_EQ(wheels.current_A[i], 1.5 + i);
    EXPECT_EQ(wheels.bus_voltage_V[i], 24.0 - i);
    EXPECT_EQ(wheels.statusword[i], 0x0637 + i);
    EXPECT_EQ(wheels.fault_bits[i], static_cast<std::uint32_t>(i));
    EXPECT_EQ(wheels.nmt_state[i], 0x05);
    EXPECT_EQ(wheels.planned_force_N[i], s.result.force_budget.planned_force_N[i]);
    EXPECT_EQ(wheels.force_min_N[i], s.result.force_budget.min_force_N[i]);
    EXPECT_EQ(wheels.force_max_N[i], s.result.force_budget.max_force_N[i]);
  }
  // force_limits off: the budget fields say 0.
  s.result.force_budget_sent = false;
  fillWheelStates(s, stamp, wheels);
  EXPECT_EQ(wheels.planned_force_N, (std::vector<double>{0.0, 0.0, 0.0}));
  EXPECT_EQ(wheels.force_max_N, (std::vector<double>{0.0, 0.0, 0.0}));
  sensor_msgs::JointState joints = jointStateTemplate(frames(), 3);
  EXPECT_EQ(joints.name, (std::vector<std::string>{"j1", "j2", "j3"}));
  fillJointState(s, model, stamp, joints);
  EXPECT_EQ(joints.header.stamp, stamp);
  ASSERT_EQ(joints.velocity.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(joints.position[i], 3.0 + i);
    EXPECT_NEAR(joints.velocity[i], 0.2 * (i + 1) / 0.05, 1e-12);  // rim speed / r_w (Ethon: 5 cm)
  }
  EXPECT_TRUE(joints.effort.empty());
}

TEST(NodeMessages, HalfSpaceTagsAreOneBasedWheelsAndNoneIs255) {
  kiwi_controller::HalfSpace h;
  fillTag(h, ConstraintTag{ConstraintKind::kSlipBackward, 2});
  EXPECT_EQ(h.kind, kiwi_controller::HalfSpace::SLIP_BACKWARD);
  EXPECT_EQ(h.wheel, 3);
  fillTag(h, ConstraintTag{ConstraintKind::kNone, -1});
  EXPECT_EQ(h.kind, kiwi_controller::HalfSpace::NONE);
  EXPECT_EQ(h.kind, 255);
  EXPECT_EQ(h.wheel, 0);
  fillTag(h, ConstraintTag{ConstraintKind::kRimSpeed, 0});
  EXPECT_EQ(h.kind, kiwi_controller::HalfSpace::RIM_SPEED);
  EXPECT_EQ(h.wheel, 1);
  fillTag(h, ConstraintTag{ConstraintKind::kTorqueBrake, 1});
  EXPECT_EQ(h.kind, kiwi_controller::HalfSpace::TORQUE_BRAKE);
  EXPECT_EQ(h.wheel, 2);
}

TEST(NodeMessages, MaxSpeedInTheCommandedDirection) {
  Reserves r;
  r.lambda = 0.5;
  r.lambda_turn = 0.8;
  EXPECT_DOUBLE_EQ(maxSpeedInCommandedDirection(r, Twist(0.3, 0.4, 2.0)), 0.25);  // 0.5 · 0.5 m/s
  r.lambda_turn = 0.2;
  EXPECT_DOUBLE_EQ(maxSpeedInCommandedDirection(r, Twist(0.3, 0.4, 2.0)), 0.1);
  EXPECT_EQ(maxSpeedInCommandedDirection(r, Twist(0.0, 0.0, 1.0)), 0.0);  // a pure turn
}

TEST(NodeMessages, LimitsCarryTheLimitersOutputAndBothSpaces) {
  const RobotModel model = kiwi_test::ethonModel();
  LimiterWorkspace ws(model);
  LimiterInput in;
  in.requested_twist = Twist(3.0, 0.0, 0.0);  // beyond the top speed: velocity-bound
  in.measured_twist = Twist(0.2, 0.0, 0.0);
  in.dt_s = 0.01;
  NodeSnapshot s;
  limiterStep(model, in, ws, s.result.limiter);
  s.result.requested_twist = in.requested_twist;
  s.result.measured_twist = in.measured_twist;
  s.acceleration_space = ws.acceleration_space;

  NodeParams p;
  kiwi_controller::Limits m = limitsTemplate(p, ws.velocity_space);
  EXPECT_EQ(m.header.frame_id, "base_link");
  ASSERT_EQ(static_cast<int>(m.velocity_space.size()), ws.velocity_space.size);
  ASSERT_GT(ws.velocity_space.size, 0);
  for (int k = 0; k < ws.velocity_space.size; ++k) {
    for (int j = 0; j < 3; ++j) EXPECT_EQ(m.velocity_space[k].normal[j], ws.velocity_space.normal[k][j]);
    EXPECT_EQ(m.velocity_space[k].offset, ws.velocity_space.offset[k]);
    EXPECT_EQ(m.velocity_space[k].kind, kiwi_controller::HalfSpace::RIM_SPEED);
    EXPECT_EQ(m.velocity_space[k].wheel, ws.velocity_space.tag[k].wheel + 1);
  }
  const ros::Time stamp(7, 0);
  fillLimits(s, stamp, m);
  const LimiterOutput& out = s.result.limiter;
  EXPECT_EQ(m.header.stamp, stamp);
  EXPECT_EQ(m.requested_twist.x, 3.0);
  EXPECT_EQ(m.measured_twist.x, 0.2);
  EXPECT_EQ(m.limited_twist.x, out.limited_twist.x());
  EXPECT_EQ(m.limited_accel.x, out.limited_accel.x());
  EXPECT_EQ(m.requested_accel.x, out.requested_accel.x());
  EXPECT_LT(out.reserves.lambda, 1.0);  // the request is outside φ_v
  EXPECT_EQ(m.lambda, out.reserves.lambda);
  EXPECT_EQ(m.lambda_turn, out.reserves.lambda_turn);
  EXPECT_EQ(m.sigma, out.reserves.sigma);
  EXPECT_EQ(m.sigma_slip, out.reserves.sigma_slip);
  EXPECT_EQ(m.velocity_binding.kind, kiwi_controller::HalfSpace::RIM_SPEED);
  EXPECT_EQ(m.velocity_binding.wheel, out.reserves.velocity_binding.wheel + 1);
  EXPECT_GE(m.velocity_binding.wheel, 1);
  EXPECT_DOUBLE_EQ(m.max_speed_in_commanded_direction,
                   std::min(out.reserves.lambda, out.reserves.lambda_turn) * 3.0);
  EXPECT_EQ(m.zero_accel_feasible, out.reserves.zero_accel_feasible);
  EXPECT_EQ(m.projected, out.projected);
  ASSERT_EQ(static_cast<int>(m.acceleration_space.size()), ws.acceleration_space.size);
  ASSERT_GT(ws.acceleration_space.size, 0);
  for (int k = 0; k < ws.acceleration_space.size; ++k) {
    EXPECT_EQ(m.acceleration_space[k].offset, ws.acceleration_space.offset[k]);
    EXPECT_EQ(m.acceleration_space[k].normal[2], ws.acceleration_space.normal[k][2]);
    const ConstraintTag& tag = ws.acceleration_space.tag[k];
    EXPECT_NE(tag.kind, ConstraintKind::kNone);
    EXPECT_EQ(m.acceleration_space[k].kind, static_cast<std::uint8_t>(tag.kind));
    EXPECT_EQ(m.acceleration_space[k].wheel, tag.wheel + 1);
  }
}

// The friction the limits used and the slip detector's verdict: the configured μ and false
// without an IMU (today's messages), μ in use and true at a slip.
TEST(NodeMessages, LimitsCarryTheFrictionInUseAndTheSlipVerdict) {
  const RobotModel model = kiwi_test::ethonModel();
  LimiterWorkspace ws(model);
  NodeParams p;
  kiwi_controller::Limits m = limitsTemplate(p, ws.velocity_space);
  NodeSnapshot s;
  s.result.friction_in_use = model.params.friction_coefficient;  // what a cycle without an IMU reports
  s.result.limiter.wheel_speeds_mps = WheelVector::Zero(3);
  fillLimits(s, ros::Time(1, 0), m);
  EXPECT_EQ(m.friction_coefficient_in_use, 0.26);
  EXPECT_FALSE(m.slip_detected);
  s.result.friction_in_use = 0.12;
  s.estimator.slip_detected = true;
  s.estimator.friction_in_use = 0.12;
  fillLimits(s, ros::Time(2, 0), m);
  EXPECT_EQ(m.friction_coefficient_in_use, 0.12);
  EXPECT_TRUE(m.slip_detected);
}

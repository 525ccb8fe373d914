#include "kiwi_controller/node/messages.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace node {

namespace {

void fillVector(geometry_msgs::Vector3& out, const Twist& t) {
  out.x = t.x();
  out.y = t.y();
  out.z = t.z();
}

}  // namespace

geometry_msgs::Quaternion yawQuaternion(double yaw_rad) {
  geometry_msgs::Quaternion q;
  q.x = 0.0;
  q.y = 0.0;
  q.z = std::sin(0.5 * yaw_rad);
  q.w = std::cos(0.5 * yaw_rad);
  return q;
}

double maxSpeedInCommandedDirection(const Reserves& reserves, const Twist& requested_twist) {
  return std::min(reserves.lambda, reserves.lambda_turn) * std::hypot(requested_twist.x(), requested_twist.y());
}

void fillTag(kiwi_controller::HalfSpace& out, const ConstraintTag& tag) {
  out.kind = tag.kind == ConstraintKind::kNone ? static_cast<std::uint8_t>(kiwi_controller::HalfSpace::NONE)
                                               : static_cast<std::uint8_t>(tag.kind);
  out.wheel = tag.wheel < 0 ? 0 : static_cast<std::uint8_t>(tag.wheel + 1);
}

void fillHalfSpace(kiwi_controller::HalfSpace& out, const HalfSpaceSet& set, int k) {
  for (int j = 0; j < 3; ++j) out.normal[j] = set.normal[k][j];
  out.offset = set.offset[k];
  fillTag(out, set.tag[k]);
}

nav_msgs::Odometry odometryTemplate(const NodeParams& params) {
  nav_msgs::Odometry msg;
  msg.header.frame_id = params.odom_frame;
  msg.child_frame_id = params.base_frame;
  for (int i = 0; i < 6; ++i) {
    msg.pose.covariance[i * 7] = params.pose_covariance_diagonal[i];
    msg.twist.covariance[i * 7] = params.twist_covariance_diagonal[i];
  }
  return msg;
}

geometry_msgs::TransformStamped transformTemplate(const NodeParams& params) {
  geometry_msgs::TransformStamped msg;
  msg.header.frame_id = params.odom_frame;
  msg.child_frame_id = params.base_frame;
  msg.transform.rotation.w = 1.0;
  return msg;
}

kiwi_controller::WheelStates wheelStatesTemplate(int n) {
  kiwi_controller::WheelStates msg;
  msg.reference_velocity_mps.resize(n);
  msg.measured_velocity_mps.resize(n);
  msg.position_rad.resize(n);
  msg.current_A.resize(n);
  msg.bus_voltage_V.resize(n);
  msg.statusword.resize(n);
  msg.fault_bits.resize(n);
  msg.nmt_state.resize(n);
  msg.planned_force_N.resize(n);
  msg.force_min_N.resize(n);
  msg.force_max_N.resize(n);
  return msg;
}

sensor_msgs::JointState jointStateTemplate(const NodeParams& params, int n) {
  sensor_msgs::JointState msg;
  msg.name.assign(params.wheel_joints.begin(), params.wheel_joints.begin() + n);
  msg.position.resize(n);
  msg.velocity.resize(n);
  return msg;
}

kiwi_controller::Limits limitsTemplate(const NodeParams& params, const HalfSpaceSet& velocity_space) {
  kiwi_controller::Limits msg;
  msg.header.frame_id = params.base_frame;
  msg.velocity_space.resize(velocity_space.size);
  for (int k = 0; k < velocity_space.size; ++k) fillHalfSpace(msg.velocity_space[k], velocity_space, k);
  return msg;
}

void fillOdometry(const master::Odometry& odom, const ros::Time& stamp, nav_msgs::Odometry& msg) {
  msg.header.stamp = stamp;
  msg.pose.pose.position.x = odom.x_m;
  msg.pose.pose.position.y = odom.y_m;
  msg.pose.pose.position.z = 0.0;
  msg.pose.pose.orientation = yawQuaternion(odom.yaw_rad);
  msg.twist.twist.linear.x = odom.twist.x();
  msg.twist.twist.linear.y = odom.twist.y();
  msg.twist.twist.angular.z = odom.twist.z();
}

void fillTransform(const master::Odometry& odom, const ros::Time& stamp, geometry_msgs::TransformStamped& msg) {
  msg.header.stamp = stamp;
  msg.transform.translation.x = odom.x_m;
  msg.transform.translation.y = odom.y_m;
  msg.transform.rotation = yawQuaternion(odom.yaw_rad);
}

void fillWheelStates(const NodeSnapshot& s, const ros::Time& stamp, kiwi_controller::WheelStates& msg) {
  msg.header.stamp = stamp;
  const std::size_t n = std::min(msg.position_rad.size(), static_cast<std::size_t>(s.wheel_count));
  for (std::size_t i = 0; i < n; ++i) {
    const master::WheelFeedback& w = s.wheels[i];
    msg.reference_velocity_mps[i] = w.reference_rim_speed_mps;
    msg.measured_velocity_mps[i] = w.rim_speed_mps;
    msg.position_rad[i] = w.position_rad;
    msg.current_A[i] = w.current_A;
    msg.bus_voltage_V[i] = w.bus_voltage_V;
    msg.statusword[i] = w.statusword;
    msg.fault_bits[i] = w.fault_bits;
    msg.nmt_state[i] = w.nmt_state;
    const WheelForceBudget& b = s.result.force_budget;
    const bool sent = s.result.force_budget_sent && static_cast<int>(i) < b.planned_force_N.size();
    msg.planned_force_N[i] = sent ? b.planned_force_N[i] : 0.0;
    msg.force_min_N[i] = sent ? b.min_force_N[i] : 0.0;
    msg.force_max_N[i] = sent ? b.max_force_N[i] : 0.0;
  }
}

void fillJointState(const NodeSnapshot& s, const RobotModel& model, const ros::Time& stamp,
                    sensor_msgs::JointState& msg) {
  msg.header.stamp = stamp;
  const std::size_t n = std::min(msg.position.size(), static_cast<std::size_t>(s.wheel_count));
  for (std::size_t i = 0; i < n; ++i) {
    msg.position[i] = s.wheels[i].position_rad;
    msg.velocity[i] = s.wheels[i].rim_speed_mps / model.params.wheels[i].radius_m;
  }
}

void fillLimits(const NodeSnapshot& s, const ros::Time& stamp, kiwi_controller::Limits& m) {
  const LimiterOutput& out = s.result.limiter;
  m.header.stamp = stamp;
  fillVector(m.measured_twist, s.result.measured_twist);
  fillVector(m.requested_twist, s.result.requested_twist);
  fillVector(m.limited_twist, out.limited_twist);
  fillVector(m.requested_accel, out.requested_accel);
  fillVector(m.limited_accel, out.limited_accel);
  m.acceleration_space.resize(s.acceleration_space.size);
  for (int k = 0; k < s.acceleration_space.size; ++k) fillHalfSpace(m.acceleration_space[k], s.acceleration_space, k);
  const Reserves& r = out.reserves;
  m.lambda = r.lambda;
  m.lambda_turn = r.lambda_turn;
  m.sigma_slip = r.sigma_slip;
  m.sigma_torque = r.sigma_torque;
  m.sigma_tip = r.sigma_tip;
  m.sigma = r.sigma;
  fillTag(m.velocity_binding, r.velocity_binding);
  fillTag(m.turning_binding, r.turning_binding);
  fillTag(m.acceleration_binding, r.acceleration_binding);
  m.max_speed_in_commanded_direction = maxSpeedInCommandedDirection(r, s.result.requested_twist);
  m.zero_accel_feasible = r.zero_accel_feasible;
  m.projected = out.projected;
  m.mass = s.mass_kg;
  fillVector(m.cog, s.cog_m);
  m.inertia_z = s.inertia_z_kgm2;
  m.friction_coefficient_in_use = s.result.friction_in_use;
  m.slip_detected = s.estimator.slip_detected;
}

}  // namespace node
}  // namespace kiwi_controller

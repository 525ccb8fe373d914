// The node's messages from a loop snapshot, as pure functions (no ROS master, no
// publisher): odom and its tf, wheel states, joint states, limits. The *Template functions
// make a message once with everything that does not change (frames, covariances, sizes,
// the constant velocity space); the fill functions write one snapshot into it.
#pragma once

#include "kiwi_controller/HalfSpace.h"
#include "kiwi_controller/Limits.h"
#include "kiwi_controller/WheelStates.h"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/node/controller_params.hpp"
#include "kiwi_controller/node/drive_cycle.hpp"

#include <geometry_msgs/Quaternion.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/JointState.h>

namespace kiwi_controller {
namespace node {

/// A rotation by `yaw_rad` about z.
geometry_msgs::Quaternion yawQuaternion(double yaw_rad);

/// min(λ, λ_turn) · |requested linear velocity| [m/s]: the speed the robot can hold in the
/// commanded direction.
double maxSpeedInCommandedDirection(const Reserves& reserves, const Twist& requested_twist);

/// A constraint's tag: kind as HalfSpace's constants (NONE = 255), wheel 1-based (0 = none).
void fillTag(kiwi_controller::HalfSpace& out, const ConstraintTag& tag);
/// Row k of `set`.
void fillHalfSpace(kiwi_controller::HalfSpace& out, const HalfSpaceSet& set, int k);

/// odom_frame → base_frame, the covariance diagonals.
nav_msgs::Odometry odometryTemplate(const NodeParams& params);
geometry_msgs::TransformStamped transformTemplate(const NodeParams& params);
/// Every per-wheel array sized `wheel_count`.
kiwi_controller::WheelStates wheelStatesTemplate(int wheel_count);
/// The first `wheel_count` of wheel_joints as names.
sensor_msgs::JointState jointStateTemplate(const NodeParams& params, int wheel_count);
/// Frame base_frame; the velocity space (constant) filled in.
kiwi_controller::Limits limitsTemplate(const NodeParams& params, const HalfSpaceSet& velocity_space);

void fillOdometry(const master::Odometry& odom, const ros::Time& stamp, nav_msgs::Odometry& msg);
void fillTransform(const master::Odometry& odom, const ros::Time& stamp, geometry_msgs::TransformStamped& msg);
void fillWheelStates(const NodeSnapshot& s, const ros::Time& stamp, kiwi_controller::WheelStates& msg);
/// Position = the wheel angle [rad], velocity = rim speed / the model's wheel radius [rad/s].
void fillJointState(const NodeSnapshot& s, const RobotModel& model, const ros::Time& stamp, sensor_msgs::JointState& msg);
void fillLimits(const NodeSnapshot& s, const ros::Time& stamp, kiwi_controller::Limits& msg);

}  // namespace node
}  // namespace kiwi_controller

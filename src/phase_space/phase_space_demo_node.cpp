// kiwi_phase_space_demo: publishes the phase-space markers (kiwi_controller/phase_space) for
// a robot description in ~robot and a slowly varying requested twist, so the rviz view
// works without the controller. The robot is a perfect plant: each 10 ms limiter step's
// limited twist becomes the next measured twist. Also broadcasts odom → base_link as the
// identity (the robot stands at the odom origin), so config/kiwi.rviz (fixed frame odom)
// shows the markers.
//
// Parameters: ~robot (the robot YAML's `robot:` map, required), ~rate_hz (marker rate,
// default 2), ~vary (default true: the requested twist turns slowly; false: ~twist fixed),
// ~twist ([vx, vy, omega], default [0.6, 0.3, 0.8]), ~publish_odom_tf (default true), and
// the panel's placement as the controller's (docs/node.md): ~phase_space_frame,
// ~phase_space_origin_m, ~phase_space_flat, ~phase_space_columns, ~phase_space_scale.
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/phase_space/phase_space_markers.hpp"
#include "kiwi_controller/ros_common/rosparam_config.hpp"
#include "kiwi_controller/common/cli_help.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>

#include <cmath>
#include <vector>

namespace kc = kiwi_controller;

namespace {
const char* const kUsage =
    "usage: kiwi_phase_space_demo [ROS remappings]\n"
    "  The phase-space markers of a robot description for a slowly varying requested twist\n"
    "  (a perfect plant), so the rviz view works without the controller.\n"
    "  out: kiwi_controller/phase_space (visualization_msgs/MarkerArray), tf odom -> base_link\n"
    "  Parameters: ~robot (required), ~rate_hz, ~vary, ~twist, ~publish_odom_tf, ~phase_space_frame,\n"
    "  ~phase_space_origin_m, ~phase_space_flat, ~phase_space_columns, ~phase_space_scale:\n"
    "  docs/design_tool.md \"The phase-space markers\".\n"
    "  With rviz: roslaunch kiwi_controller rviz.launch demo:=true\n";
}  // namespace

int main(int argc, char** argv) {
  if (kc::cli::printHelpIfAsked(argc, argv, kUsage)) return 0;  // before ros::init: no master needed
  ros::init(argc, argv, "kiwi_phase_space_demo");
  ros::NodeHandle nh, private_nh("~");

  const kc::RobotConfigResult config = kc::loadRobotConfigFromParam(private_nh, "robot");
  if (!config.ok()) {
    ROS_FATAL("kiwi_phase_space_demo: %s", config.error.c_str());
    return 2;
  }
  const kc::RobotModelResult built = kc::buildRobotModel(config.params);
  if (!built.ok() || !built.model.has_dynamics) {
    ROS_FATAL("kiwi_phase_space_demo: %s", built.ok() ? "the acceleration spaces need exactly three wheels"
                                                      : built.error.c_str());
    return 2;
  }
  const kc::RobotModel& model = built.model;

  double rate_hz = 2.0;
  bool vary = true, publish_odom_tf = true;
  std::vector<double> fixed_twist{0.6, 0.3, 0.8};
  private_nh.param("rate_hz", rate_hz, rate_hz);
  private_nh.param("vary", vary, vary);
  private_nh.param("twist", fixed_twist, fixed_twist);
  private_nh.param("publish_odom_tf", publish_odom_tf, publish_odom_tf);
  if (!(rate_hz > 0.0) || fixed_twist.size() != 3) {
    ROS_FATAL("kiwi_phase_space_demo: ~rate_hz must be > 0 and ~twist must have 3 numbers");
    return 2;
  }

  kc::PhaseSpaceMarkerOptions options;
  std::vector<double> origin(options.origin_m.data(), options.origin_m.data() + 3);
  private_nh.param("phase_space_frame", options.frame_id, options.frame_id);
  XmlRpc::XmlRpcValue origin_param;  // a list of numbers; integers count (YAML's [10, 9, 0])
  if (private_nh.getParam("phase_space_origin_m", origin_param)) {
    origin.clear();
    for (int i = 0; origin_param.getType() == XmlRpc::XmlRpcValue::TypeArray && i < origin_param.size(); ++i) {
      XmlRpc::XmlRpcValue& v = origin_param[i];
      if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) origin.push_back(static_cast<double>(v));
      else if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) origin.push_back(static_cast<int>(v));
    }
  }
  private_nh.param("phase_space_flat", options.flat, options.flat);
  private_nh.param("phase_space_columns", options.columns, options.columns);
  private_nh.param("phase_space_scale", options.scale, options.scale);
  if (origin.size() != 3) {
    ROS_FATAL("kiwi_phase_space_demo: ~phase_space_origin_m: expected a list of 3 numbers");
    return 2;
  }
  options.origin_m = Eigen::Vector3d(origin[0], origin[1], origin[2]);
  const std::string bad_options = kc::validatePhaseSpaceMarkerOptions(options, "~phase_space_");
  if (!bad_options.empty()) {
    ROS_FATAL("kiwi_phase_space_demo: %s", bad_options.c_str());
    return 2;
  }

  tf2_ros::StaticTransformBroadcaster tf_broadcaster;
  if (publish_odom_tf) {
    geometry_msgs::TransformStamped identity;
    identity.header.stamp = ros::Time::now();
    identity.header.frame_id = "odom";
    identity.child_frame_id = "base_link";
    identity.transform.rotation.w = 1.0;
    tf_broadcaster.sendTransform(identity);
  }

  ros::Publisher publisher = nh.advertise<visualization_msgs::MarkerArray>("kiwi_controller/phase_space", 1);
  const kc::PhaseSpaceMarkerBuilder builder(model, options);
  ROS_INFO("kiwi_phase_space_demo: angular axes scaled by %.4f m (velocity) and %.4f m (acceleration); "
           "panel of %d columns, cells %.2f m x %.2f m, from (%.2f, %.2f, %.2f) in %s",
           builder.velocityAngularScale(), builder.accelerationAngularScale(), options.columns,
           builder.layout().cell_width_m, builder.layout().cell_height_m, options.origin_m.x(), options.origin_m.y(),
           options.origin_m.z(), options.frame_id.c_str());

  kc::LimiterWorkspace workspace(model);
  kc::LimiterInput input;
  kc::LimiterOutput output;
  input.dt_s = 0.01;
  const ros::WallTime start = ros::WallTime::now();
  visualization_msgs::MarkerArray markers;
  ros::Rate rate(rate_hz);
  while (ros::ok()) {
    const double t_s = (ros::WallTime::now() - start).toSec();
    // Slowly turning request, fast enough to leave φ_v in some directions (|v| up to 1.1 m/s).
    const kc::Twist requested = vary ? kc::Twist(1.1 * std::cos(0.25 * t_s), 1.1 * std::sin(0.25 * t_s),
                                                 1.2 * std::sin(0.11 * t_s))
                                     : kc::Twist(fixed_twist[0], fixed_twist[1], fixed_twist[2]);
    const int steps = std::max(1, static_cast<int>(std::lround(1.0 / (rate_hz * input.dt_s))));
    for (int k = 0; k < steps; ++k) {
      input.requested_twist = requested;
      kc::limiterStep(model, input, workspace, output);
      input.measured_twist = output.limited_twist;
    }
    // Publish only while someone listens (building the meshes is not free).
    if (publisher.getNumSubscribers() > 0) {
      Eigen::Vector3d drive_N, load_N;
      kc::wheelForces(model, kc::cogAcceleration(model, input.measured_twist, output.limited_accel), drive_N, load_N);
      builder.build(input.measured_twist, requested, output, drive_N, load_N, ros::Time::now(), markers);
      publisher.publish(markers);
    }
    ros::spinOnce();
    rate.sleep();
  }
  return 0;
}

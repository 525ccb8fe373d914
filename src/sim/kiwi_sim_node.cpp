// kiwi_sim: the simulated kiwi robot (three amplifier firmware instances, motors, battery,
// encoders, rigid body with slip) on the same CAN bus as the controller node.
//
// Parameters (private):
//   ~robot              robot description (as config/ethon.yaml's `robot:`); falls back to `robot`
//   ~sim                simulator parameters (config/sim.yaml's `sim:`), all optional
//   ~can_interface      "udp://239.255.0.1:30000" (default) or a SocketCAN name ("vcan0", "can0")
//   ~can_fd             true: the amplifiers' classical frames go on the bus as CAN FD frames with
//                       bit-rate switch (can/fd_framing_transport.h); default false
//   ~publish_clock      true: simulated time, published on /clock (set /use_sim_time for the
//                       other nodes); false: the simulation steps against the wall clock
//   ~real_time_factor   with publish_clock: simulated seconds per wall second; <= 0 = as fast
//                       as possible (default 1.0)
//   ~publish_rate_hz    ground truth and wheel slip rate in simulated time (default 100)
//   ~mass_from_urdf     true: the plant's mass, CoG and I_z come from robot_description's
//                       links (and its arm's joints), not from ~robot (default false)
//   ~wheel_joints       robot_description's wheel joints, not part of the arm
//                       (default [wheel_1_joint, wheel_2_joint, wheel_3_joint])
//   ~arm_trajectory     with mass_from_urdf: [{t: s, positions: {joint: value}}, ...], linear
//                       in simulated time from the start, held before the first and after the last
// With sim.imu.enabled: imu/data (sensor_msgs/Imu at sim.imu.rate_hz, stamped with the sample's
// simulated time, frame sim.imu.frame_id, no orientation) and, unless sim.imu.publish_tf is
// false, the static tf base_link → frame_id of the mount. With sim.friction_regions:
// sim/friction_regions (visualization_msgs/MarkerArray, latched, odom: outline + μ per region).
// Publishes sim/ground_truth (nav_msgs/Odometry, odom → base_link; NOT on tf),
// sim/wheel_slip (kiwi_controller/WheelSlip), sim/tip_over (kiwi_controller/TipOver, latched),
// /clock (rosgraph_msgs/Clock) when publish_clock is true.
// With mass_from_urdf: joint_states (sensor_msgs/JointState, the arm's joints only; the node
// publishes the wheels' under the same topic and robot_state_publisher merges by name).
// sim/payload (geometry_msgs/InertiaStamped, frame base_link or a link of the simulator's tree,
// mass 0 removes) changes the true rigid body between two steps.
// Fault injection (docs/faults.md): std_msgs/String commands on sim/inject_fault
// ("silence wheel=2 duration=1", syntax in include/kiwi_controller/sim/fault_injection.hpp);
// each applied command is echoed on sim/fault_applied in its canonical form, a refused one
// is logged as an error with the reason and not echoed.
#include "kiwi_controller/can/fd_framing_transport.h"
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/ros_common/rosparam_config.hpp"
#include "kiwi_controller/sim/mass_truth.hpp"
#include "kiwi_controller/sim/simulated_robot.hpp"
#include "kiwi_controller/urdf_model/urdf_tree.hpp"
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/common/format_number.hpp"
#include "kiwi_controller/ros_common/renamed_params.hpp"

#include <kiwi_controller/TipOver.h>
#include <kiwi_controller/WheelSlip.h>
#include <geometry_msgs/InertiaStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <geometry_msgs/TransformStamped.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/String.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

using namespace kiwi_controller;

namespace {

int fail(const std::string& line) {
  std::fprintf(stderr, "kiwi_sim: %s\n", line.c_str());
  ROS_FATAL_STREAM("kiwi_sim: " << line);
  return 1;
}

const char* const kUsage = R"(usage: kiwi_sim [ROS remappings]
  The simulated kiwi robot: three amplifier firmware instances, motors, battery, encoders
  and a rigid body with wheel slip, on the controller's CAN bus (~can_interface).
  in:  CAN frames; sim/inject_fault (std_msgs/String, docs/faults.md);
       sim/payload (geometry_msgs/InertiaStamped)
  out: sim/ground_truth (nav_msgs/Odometry), sim/wheel_slip, sim/tip_over, sim/fault_applied,
       /clock (with ~publish_clock), joint_states (the arm's, with ~mass_from_urdf),
       imu/data (sensor_msgs/Imu) and tf_static base_link -> imu frame (with sim.imu.enabled),
       sim/friction_regions (visualization_msgs/MarkerArray, with sim.friction_regions)
  Parameters: ~robot, ~sim, ~can_interface, ~can_fd, ~publish_clock, ~real_time_factor,
  ~publish_rate_hz, ~mass_from_urdf, ~wheel_joints, ~arm_trajectory: docs/simulator.md
  "ROS node kiwi_sim". With the controller:
  roslaunch kiwi_controller simulated_robot.launch
)";

double asNumber(const XmlRpc::XmlRpcValue& v, bool* ok) {
  *ok = true;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(v);
  *ok = false;
  return 0.0;
}

// ~arm_trajectory: a list of {t: seconds, positions: {joint_name: value}}.
std::string parseArmTrajectory(XmlRpc::XmlRpcValue& value, std::vector<sim::ArmWaypoint>& out) {
  if (value.getType() != XmlRpc::XmlRpcValue::TypeArray)
    return "~arm_trajectory: must be a list of {t: seconds, positions: {joint: value}}";
  for (int k = 0; k < value.size(); ++k) {
    const std::string where = "~arm_trajectory[" + std::to_string(k) + "]";
    XmlRpc::XmlRpcValue& w = value[k];
    if (w.getType() != XmlRpc::XmlRpcValue::TypeStruct || !w.hasMember("t") || !w.hasMember("positions"))
      return where + ": must be {t: seconds, positions: {joint: value}}";
    for (auto it = w.begin(); it != w.end(); ++it)
      if (it->first != "t" && it->first != "positions") return where + ": unknown key '" + it->first + "'";
    sim::ArmWaypoint waypoint;
    bool ok = false;
    waypoint.t_s = asNumber(w["t"], &ok);
    if (!ok) return where + " t: must be a number";
    XmlRpc::XmlRpcValue& positions = w["positions"];
    if (positions.getType() != XmlRpc::XmlRpcValue::TypeStruct) return where + " positions: must be {joint: value}";
    for (auto it = positions.begin(); it != positions.end(); ++it) {
      const double v = asNumber(it->second, &ok);
      if (!ok) return where + " positions " + it->first + ": must be a number";
      waypoint.positions.emplace_back(it->first, v);
    }
    out.push_back(waypoint);
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;  // before ros::init: no master needed
  ros::init(argc, argv, "kiwi_sim");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  // Robot: ~robot, else the global `robot`.
  const bool private_robot = pnh.hasParam("robot");
  const RobotConfigResult robot =
      private_robot ? loadRobotConfigFromParam(pnh, "robot") : loadRobotConfigFromParam(nh, "robot");
  if (!robot.ok()) return fail(robot.error);
  const RobotModelResult built = buildRobotModel(robot.params);
  if (!built.ok()) return fail((private_robot ? "~" : "") + built.error);

  FlatConfig sim_flat;
  if (pnh.hasParam("sim")) {
    XmlRpc::XmlRpcValue value;
    pnh.getParam("sim", value);
    const std::string error = flattenXmlRpc(value, "sim", sim_flat);
    if (!error.empty()) return fail("~" + error);
  }
  const sim::SimParamsResult sim_params = sim::parseSimParams(sim_flat);
  if (!sim_params.ok()) return fail("~" + sim_params.error);

  std::string can_interface;
  pnh.param<std::string>("can_interface", can_interface, "udp://239.255.0.1:30000");
  bool can_fd = false;
  pnh.param("can_fd", can_fd, false);
  bool publish_clock = false;
  pnh.param("publish_clock", publish_clock, false);
  double real_time_factor = 1.0;
  pnh.param("real_time_factor", real_time_factor, 1.0);
  if (!std::isfinite(real_time_factor)) return fail("~real_time_factor: must be a number");
  const std::string renamed = refuseRenamedParams(pnh, {{"publish_rate_Hz", "publish_rate_hz"}});
  if (!renamed.empty()) return fail(renamed);
  double publish_rate_hz = 100.0;
  pnh.param("publish_rate_hz", publish_rate_hz, 100.0);
  if (!(publish_rate_hz > 0.0 && publish_rate_hz <= sim_params.params.physics_rate_hz))
    return fail("~publish_rate_hz: must be in (0, sim.physics_rate_hz]");

  // The true mass distribution: robot_description's tree with its arm, or the YAML's body.
  bool mass_from_urdf = false;
  pnh.param("mass_from_urdf", mass_from_urdf, false);
  std::vector<std::string> wheel_joints{"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"};
  const bool wheel_joints_given = pnh.hasParam("wheel_joints");
  if (wheel_joints_given && !pnh.getParam("wheel_joints", wheel_joints))
    return fail("~wheel_joints: must be a list of joint names");
  KinematicTree tree = sim::singleBodyTree(built.model.params);
  std::vector<std::string> arm_joints;
  sim::ArmTrajectory arm_trajectory;
  if (mass_from_urdf) {
    std::string urdf_xml;
    if (!nh.getParam("robot_description", urdf_xml) || urdf_xml.empty())
      return fail("~mass_from_urdf: true needs robot_description (a URDF)");
    UrdfTreeResult parsed = kinematicTreeFromUrdf(urdf_xml);
    if (!parsed.ok()) return fail(parsed.error);
    tree = parsed.tree;
    for (const std::string& name : wheel_joints) {
      if (std::find(tree.joint_names.begin(), tree.joint_names.end(), name) != tree.joint_names.end()) continue;
      if (wheel_joints_given) return fail("~wheel_joints: '" + name + "' is not a moving joint of robot_description");
      ROS_WARN_STREAM("kiwi_sim: robot_description has no wheel joint '" << name << "' (set ~wheel_joints)");
    }
    arm_joints = sim::armJointNames(tree, wheel_joints);
    if (pnh.hasParam("arm_trajectory")) {
      XmlRpc::XmlRpcValue value;
      pnh.getParam("arm_trajectory", value);
      std::vector<sim::ArmWaypoint> waypoints;
      std::string bad = parseArmTrajectory(value, waypoints);
      if (bad.empty()) bad = sim::buildArmTrajectory(tree, arm_joints, waypoints, arm_trajectory);
      if (!bad.empty()) return fail(bad.front() == '~' ? bad : "~" + bad);
    }
  } else if (pnh.hasParam("arm_trajectory")) {
    return fail("~arm_trajectory: needs ~mass_from_urdf: true (the arm's links come from robot_description)");
  }
  sim::MassTruth truth(tree);
  truth.followTrajectory(arm_trajectory, 0.0);
  truth.update();
  RobotModel model = built.model;
  if (mass_from_urdf) {
    const RobotModelResult with_arm = buildRobotModel(truth.robotParams(robot.params));
    if (!with_arm.ok()) return fail("robot_description (mass properties at t = 0): " + with_arm.error);
    model = with_arm.model;
  }

  std::string error;
  std::unique_ptr<can::Transport> bus = can::openTransport(can_interface, &error, can_fd);
  if (!bus) return fail("~can_interface: " + error);
  if (can_fd) {
    bus = can::FdFramingTransport::wrap(std::move(bus), &error);
    if (!bus) return fail("~can_fd: " + error);
    ROS_INFO_STREAM("kiwi_sim: CAN " << bus->describe());
  }
  std::unique_ptr<sim::SimulatedRobot> robot_sim =
      sim::SimulatedRobot::create(model, sim_params.params, bus.get(), &error);
  if (!robot_sim) return fail(error);

  ros::Publisher clock_pub;
  if (publish_clock) clock_pub = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
  ros::Publisher odom_pub = nh.advertise<nav_msgs::Odometry>("sim/ground_truth", 10);
  ros::Publisher slip_pub = nh.advertise<kiwi_controller::WheelSlip>("sim/wheel_slip", 10);
  ros::Publisher tip_pub = nh.advertise<kiwi_controller::TipOver>("sim/tip_over", 1, true);
  ros::Publisher fault_applied_pub = nh.advertise<std_msgs::String>("sim/fault_applied", 10);
  // Callbacks run in the spinOnce() of the stepping loop below, so an injection starts
  // between two physics steps, at most 10 steps after its arrival.
  sim::SimulatedRobot* const robot_ptr = robot_sim.get();
  ros::Subscriber fault_sub = nh.subscribe<std_msgs::String>(
      "sim/inject_fault", 20, [robot_ptr, &fault_applied_pub](const std_msgs::String::ConstPtr& msg) {
        sim::FaultCommand command;
        const std::string error = sim::parseFaultCommand(msg->data, command);
        if (!error.empty()) {
          ROS_ERROR_STREAM("kiwi_sim: sim/inject_fault '" << msg->data << "' refused: " << error);
          return;
        }
        const std::string refused = robot_ptr->injectFault(command);
        if (!refused.empty()) {
          ROS_ERROR_STREAM("kiwi_sim: sim/inject_fault '" << msg->data << "' refused: " << refused);
          return;
        }
        std_msgs::String applied;
        applied.data = sim::formatFaultCommand(command);
        fault_applied_pub.publish(applied);
        ROS_WARN_STREAM("kiwi_sim: fault injected at t = " << robot_ptr->timeS() << " s: " << applied.data);
      });
  ros::Subscriber payload_sub = nh.subscribe<geometry_msgs::InertiaStamped>(
      "sim/payload", 20, [&truth, robot_ptr](const geometry_msgs::InertiaStamped::ConstPtr& msg) {
        RigidBody body;
        body.mass_kg = msg->inertia.m;
        body.com_m << msg->inertia.com.x, msg->inertia.com.y, msg->inertia.com.z;
        const geometry_msgs::Inertia& i = msg->inertia;
        body.inertia_about_com_kgm2 << i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz;
        const std::string frame = msg->header.frame_id;
        const std::string error = truth.setPayload(frame, body);
        if (!error.empty()) {
          ROS_ERROR_STREAM("kiwi_sim: sim/payload refused: " << error);
          return;
        }
        ROS_INFO_STREAM("kiwi_sim: payload " << frame << (body.mass_kg == 0.0 ? std::string(" removed") : " " + std::to_string(body.mass_kg) + " kg") << " at t = " << robot_ptr->timeS()
                        << " s (" << truth.payloadCount() << " payloads)");
      });
  ros::Publisher joints_pub;
  sensor_msgs::JointState joints;
  if (!arm_joints.empty()) {
    joints_pub = nh.advertise<sensor_msgs::JointState>("joint_states", 10);
    joints.name = arm_joints;
    joints.position.resize(arm_joints.size());
  }
  std::vector<int> arm_index;
  for (const std::string& name : arm_joints)
    arm_index.push_back(static_cast<int>(std::find(tree.joint_names.begin(), tree.joint_names.end(), name) -
                                         tree.joint_names.begin()));
  if (mass_from_urdf)
    ROS_INFO_STREAM("kiwi_sim: mass properties from robot_description: " << truth.whole().mass_kg << " kg, "
                    << arm_joints.size() << " arm joints, trajectory "
                    << (arm_trajectory.empty() ? std::string("none") : "until t = " + std::to_string(arm_trajectory.endS()) + " s"));
  ROS_INFO_STREAM("kiwi_sim: " << bus->describe() << ", " << sim_params.params.physics_rate_hz
                  << " Hz physics, " << (publish_clock ? "simulated time on /clock" : "wall-clock time")
                  << ", node ids " << int(sim_params.params.first_node_id) << ".."
                  << int(sim_params.params.first_node_id) + 2);

  // The IMU: imu/data and the mount's static tf.
  ros::Publisher imu_pub;
  sensor_msgs::Imu imu_msg;
  std::unique_ptr<tf2_ros::StaticTransformBroadcaster> imu_tf;
  const sim::ImuParams& imu_params = sim_params.params.imu;
  if (imu_params.enabled) {
    imu_pub = nh.advertise<sensor_msgs::Imu>("imu/data", 50);
    imu_msg.header.frame_id = imu_params.frame_id;
    imu_msg.orientation_covariance[0] = -1.0;  // no orientation estimate
    for (int k = 0; k < 3; ++k) {
      imu_msg.angular_velocity_covariance[4 * k] = robot_sim->imu()->gyroVariance();
      imu_msg.linear_acceleration_covariance[4 * k] = robot_sim->imu()->accelVariance();
    }
    if (imu_params.publish_tf) {
      geometry_msgs::TransformStamped mount;
      mount.header.stamp = publish_clock ? ros::Time(0, 0) : ros::Time::now();
      mount.header.frame_id = "base_link";
      mount.child_frame_id = imu_params.frame_id;
      mount.transform.translation.x = imu_params.mount_xyz_m.x();
      mount.transform.translation.y = imu_params.mount_xyz_m.y();
      mount.transform.translation.z = imu_params.mount_xyz_m.z();
      const Eigen::Quaterniond q(robot_sim->imu()->rotation());
      mount.transform.rotation.x = q.x();
      mount.transform.rotation.y = q.y();
      mount.transform.rotation.z = q.z();
      mount.transform.rotation.w = q.w();
      imu_tf = std::make_unique<tf2_ros::StaticTransformBroadcaster>();
      imu_tf->sendTransform(mount);
    }
    ROS_INFO_STREAM("kiwi_sim: IMU (ICM-42688-P model) on imu/data at " << imu_params.rate_hz << " Hz, frame "
                    << imu_params.frame_id << " at (" << imu_params.mount_xyz_m.transpose() << ") m, rpy ("
                    << imu_params.mount_rpy_rad.transpose() << ") rad, seed " << imu_params.seed
                    << (imu_params.publish_tf ? ", static tf base_link -> " + imu_params.frame_id : std::string()));
  }
  // The floor's regions for rviz: one closed outline per region (odom), latched; its μ as text.
  ros::Publisher regions_pub;
  if (!sim_params.params.friction_regions.empty()) {
    regions_pub = nh.advertise<visualization_msgs::MarkerArray>("sim/friction_regions", 1, true);
    visualization_msgs::MarkerArray regions;
    int id = 0;
    for (const sim::FrictionRegion& region : sim_params.params.friction_regions) {
      visualization_msgs::Marker outline;
      outline.header.frame_id = "odom";
      outline.ns = "friction_regions";
      outline.id = id++;
      outline.type = visualization_msgs::Marker::LINE_STRIP;
      outline.action = visualization_msgs::Marker::ADD;
      outline.pose.orientation.w = 1.0;
      outline.scale.x = 0.02;
      // Blue for a low μ, green for a high one (0.1 .. 1.0).
      const double grip = std::min(1.0, std::max(0.0, (region.mu - 0.1) / 0.9));
      outline.color.r = 0.1f;
      outline.color.g = static_cast<float>(grip);
      outline.color.b = static_cast<float>(1.0 - grip);
      outline.color.a = 1.0f;
      for (std::size_t k = 0; k <= region.polygon.size(); ++k) {
        geometry_msgs::Point point;
        point.x = region.polygon[k % region.polygon.size()].x();
        point.y = region.polygon[k % region.polygon.size()].y();
        outline.points.push_back(point);
      }
      visualization_msgs::Marker label = outline;
      label.id = id++;
      label.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
      label.points.clear();
      label.scale.z = 0.15;
      label.text = "mu " + formatNumber(region.mu, 3);
      for (const Eigen::Vector2d& v : region.polygon) {
        label.pose.position.x += v.x() / region.polygon.size();
        label.pose.position.y += v.y() / region.polygon.size();
      }
      regions.markers.push_back(outline);
      regions.markers.push_back(label);
    }
    regions_pub.publish(regions);
  }
  if (!sim_params.params.friction_regions.empty())
    ROS_INFO_STREAM("kiwi_sim: " << sim_params.params.friction_regions.size()
                    << " friction regions on the floor (the last listed wins where they overlap), outside mu = "
                    << model.params.friction_coefficient);

  // Preallocated messages.
  nav_msgs::Odometry odom;
  odom.header.frame_id = "odom";
  odom.child_frame_id = "base_link";
  // Ground truth is exact: zero covariance.
  kiwi_controller::WheelSlip slip;
  slip.slipping.resize(sim::kSimWheels);
  slip.slip_speed_mps.resize(sim::kSimWheels);
  slip.drive_force_N.resize(sim::kSimWheels);
  slip.load_N.resize(sim::kSimWheels);
  rosgraph_msgs::Clock clock;
  bool tip_published = false;

  const int steps_per_publish =
      std::max(1, static_cast<int>(std::lround(sim_params.params.physics_rate_hz / publish_rate_hz)));
  const auto wall_start = std::chrono::steady_clock::now();
  const ros::Time ros_start = publish_clock ? ros::Time(0, 0) : ros::Time(ros::WallTime::now().toSec());
  const double pace = publish_clock ? real_time_factor : 1.0;  // simulated s per wall s
  std::uint64_t step_count = 0;
  while (ros::ok()) {
    // Between two steps: the arm at this step's start time, payloads from the last spinOnce.
    truth.followTrajectory(arm_trajectory, robot_sim->timeS());
    const std::string mass_error = truth.updatePlant(robot_sim->plant());
    if (!mass_error.empty()) ROS_ERROR_STREAM_THROTTLE(1.0, "kiwi_sim: mass properties refused: " << mass_error);
    robot_sim->step();
    ++step_count;
    const ros::Time stamp = ros_start + ros::Duration().fromNSec(robot_sim->timeNs());
    if (publish_clock) {
      clock.clock = stamp;
      clock_pub.publish(clock);
    }
    if (robot_sim->imuMessageDue()) {
      const sim::ImuReading& r = robot_sim->imuMessage();
      imu_msg.header.stamp = ros_start + ros::Duration().fromNSec(r.stamp_ns);
      imu_msg.angular_velocity.x = r.angular_velocity_rad_s.x();
      imu_msg.angular_velocity.y = r.angular_velocity_rad_s.y();
      imu_msg.angular_velocity.z = r.angular_velocity_rad_s.z();
      imu_msg.linear_acceleration.x = r.linear_acceleration_mps2.x();
      imu_msg.linear_acceleration.y = r.linear_acceleration_mps2.y();
      imu_msg.linear_acceleration.z = r.linear_acceleration_mps2.z();
      imu_pub.publish(imu_msg);
    }
    const sim::RigidBodyPlant& plant = robot_sim->plant();
    if (plant.tippedOver() && !tip_published) {
      kiwi_controller::TipOver tip;
      tip.header.stamp = stamp;
      tip.header.frame_id = "base_link";
      tip.wheel = static_cast<std::uint8_t>(plant.tipWheel() + 1);
      tip.cog_acceleration.x = plant.tipCogAcceleration().x();
      tip.cog_acceleration.y = plant.tipCogAcceleration().y();
      tip.cog_acceleration.z = 0.0;
      tip_pub.publish(tip);
      tip_published = true;
      ROS_ERROR_STREAM("kiwi_sim: tip-over, wheel " << plant.tipWheel() + 1 << " lost its load at a_cog = ("
                       << plant.tipCogAcceleration().x() << ", " << plant.tipCogAcceleration().y() << ") m/s^2");
    }
    if (step_count % steps_per_publish == 0) {
      const sim::PlantState& s = plant.state();
      odom.header.stamp = stamp;
      odom.pose.pose.position.x = s.pose.x();
      odom.pose.pose.position.y = s.pose.y();
      odom.pose.pose.position.z = 0.0;
      odom.pose.pose.orientation.x = 0.0;
      odom.pose.pose.orientation.y = 0.0;
      odom.pose.pose.orientation.z = std::sin(0.5 * s.pose.z());
      odom.pose.pose.orientation.w = std::cos(0.5 * s.pose.z());
      odom.twist.twist.linear.x = s.twist.x();
      odom.twist.twist.linear.y = s.twist.y();
      odom.twist.twist.angular.z = s.twist.z();
      odom_pub.publish(odom);
      const sim::ContactReport& c = plant.contacts();
      slip.header.stamp = stamp;
      slip.header.frame_id = "base_link";
      for (int i = 0; i < sim::kSimWheels; ++i) {
        slip.slipping[i] = c.slipping[i];
        slip.slip_speed_mps[i] = -c.slip_speed_mps(i);  // message: contact speed minus rim speed
        slip.drive_force_N[i] = c.drive_force_N(i);
        slip.load_N[i] = c.load_N(i);
      }
      slip.tipped_over = plant.tippedOver();
      slip_pub.publish(slip);
      if (!arm_joints.empty()) {
        joints.header.stamp = stamp;
        for (std::size_t j = 0; j < arm_index.size(); ++j) joints.position[j] = truth.jointPositions()[arm_index[j]];
        joints_pub.publish(joints);
      }
    }
    // Pace: simulated time t is due at wall time start + t / pace.
    if (pace > 0.0) {
      const auto due = wall_start + std::chrono::nanoseconds(static_cast<std::int64_t>(
                                        static_cast<double>(robot_sim->timeNs()) / pace));
      std::this_thread::sleep_until(due);
    }
    // Every 10 steps (10 ms at 1 kHz): fault injections start within 10 ms.
    if (step_count % 10 == 0) ros::spinOnce();
  }
  return 0;
}

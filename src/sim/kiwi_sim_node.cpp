// kiwi_sim: the simulated kiwi robot (three amplifier firmware instances, motors, battery,
// encoders, rigid body with slip) on the same CAN bus as the controller node.
//
// Parameters (private):
//   ~robot              robot description (as config/ethon.yaml's `robot:`); falls back to `robot`
//   ~sim                simulator parameters (config/sim.yaml's `sim:`), all optional
//   ~can_interface      "udp://239.255.0.1:30000" (default) or a SocketCAN name ("vcan0", "can0")
//   ~publish_clock      true: simulated time, published on /clock (set /use_sim_time for the
//                       other nodes); false: the simulation steps against the wall clock
//   ~real_time_factor   with publish_clock: simulated seconds per wall second; <= 0 = as fast
//                       as possible (default 1.0)
//   ~publish_rate_hz    ground truth and wheel slip rate in simulated time (default 100)
// Publishes sim/ground_truth (nav_msgs/Odometry, odom → base_link; NOT on tf),
// sim/wheel_slip (kiwi_controller/WheelSlip), sim/tip_over (kiwi_controller/TipOver, latched),
// /clock (rosgraph_msgs/Clock) when publish_clock is true.
// Fault injection (docs/faults.md): std_msgs/String commands on sim/inject_fault
// ("silence wheel=2 duration=1", syntax in include/kiwi_controller/sim/fault_injection.hpp);
// each applied command is echoed on sim/fault_applied in its canonical form, a refused one
// is logged as an error with the reason and not echoed.
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/ros_common/rosparam_config.hpp"
#include "kiwi_controller/sim/simulated_robot.hpp"
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/ros_common/renamed_params.hpp"

#include <kiwi_controller/TipOver.h>
#include <kiwi_controller/WheelSlip.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <std_msgs/String.h>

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
  in:  CAN frames; sim/inject_fault (std_msgs/String, docs/faults.md)
  out: sim/ground_truth (nav_msgs/Odometry), sim/wheel_slip, sim/tip_over, sim/fault_applied,
       /clock (with ~publish_clock)
  Parameters: ~robot, ~sim, ~can_interface, ~publish_clock, ~real_time_factor,
  ~publish_rate_hz: docs/simulator.md "ROS node kiwi_sim". With the controller:
  roslaunch kiwi_controller simulated_robot.launch
)";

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

  std::string error;
  std::unique_ptr<can::Transport> bus = can::openTransport(can_interface, &error);
  if (!bus) return fail("~can_interface: " + error);
  std::unique_ptr<sim::SimulatedRobot> robot_sim =
      sim::SimulatedRobot::create(built.model, sim_params.params, bus.get(), &error);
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
        robot_ptr->injectFault(command);
        std_msgs::String applied;
        applied.data = sim::formatFaultCommand(command);
        fault_applied_pub.publish(applied);
        ROS_WARN_STREAM("kiwi_sim: fault injected at t = " << robot_ptr->timeS() << " s: " << applied.data);
      });
  ROS_INFO_STREAM("kiwi_sim: " << bus->describe() << ", " << sim_params.params.physics_rate_hz
                  << " Hz physics, " << (publish_clock ? "simulated time on /clock" : "wall-clock time")
                  << ", node ids " << int(sim_params.params.first_node_id) << ".."
                  << int(sim_params.params.first_node_id) + 2);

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
    robot_sim->step();
    ++step_count;
    const ros::Time stamp = ros_start + ros::Duration().fromNSec(robot_sim->timeNs());
    if (publish_clock) {
      clock.clock = stamp;
      clock_pub.publish(clock);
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

// rostest for the kiwi_sim node: /clock advances, sim/ground_truth is odom → base_link, and
// the package's master (master::CanMaster) on the node's UDP bus drives the robot forward by
// the expected distance.
// Time-outs use wall time (ros::Time follows /clock here).
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/ros_common/rosparam_config.hpp"
#include "kiwi_controller/sim/simulated_robot.hpp"

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <mutex>
#include <thread>

using namespace kiwi_controller;

namespace {

std::mutex g_mutex;
ros::Time g_first_clock, g_last_clock;
int g_clock_count = 0;
nav_msgs::Odometry g_odom;
int g_odom_count = 0;

void onClock(const rosgraph_msgs::ClockConstPtr& m) {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_clock_count == 0) g_first_clock = m->clock;
  g_last_clock = m->clock;
  ++g_clock_count;
}

void onOdom(const nav_msgs::OdometryConstPtr& m) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_odom = *m;
  ++g_odom_count;
}

bool waitFor(const std::function<bool()>& condition, double wall_timeout_s) {
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(wall_timeout_s);
  while (ros::WallTime::now() < deadline) {
    {
      std::lock_guard<std::mutex> lock(g_mutex);
      if (condition()) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::lock_guard<std::mutex> lock(g_mutex);
  return condition();
}

TEST(KiwiSimNode, ClockAdvances) {
  ASSERT_TRUE(waitFor([] { return g_clock_count >= 10; }, 20.0)) << "no /clock";
  ASSERT_TRUE(waitFor([] { return (g_last_clock - g_first_clock).toSec() >= 0.5; }, 10.0));
}

TEST(KiwiSimNode, GroundTruthIsOdomToBaseLink) {
  ASSERT_TRUE(waitFor([] { return g_odom_count >= 5; }, 20.0)) << "no sim/ground_truth";
  std::lock_guard<std::mutex> lock(g_mutex);
  EXPECT_EQ(g_odom.header.frame_id, "odom");
  EXPECT_EQ(g_odom.child_frame_id, "base_link");
  EXPECT_NEAR(g_odom.pose.pose.orientation.w, 1.0, 1e-6);  // starts at rest at the origin
}

TEST(KiwiSimNode, CommandedForwardVelocityMovesTheGroundTruthForward) {
  ros::NodeHandle pnh("~");
  std::string can_interface;
  ASSERT_TRUE(pnh.getParam("can_interface", can_interface));
  ros::NodeHandle nh;
  const RobotConfigResult robot = loadRobotConfigFromParam(ros::NodeHandle("kiwi_sim"), "robot");
  ASSERT_TRUE(robot.ok()) << robot.error;
  const RobotModelResult built = buildRobotModel(robot.params);
  ASSERT_TRUE(built.ok());
  std::string error;
  std::unique_ptr<can::Transport> bus = can::openTransport(can_interface, &error);
  ASSERT_TRUE(bus) << error;
  // Nodes 1-3 (the node's default sim parameters), the robot's wheels and gear.
  const master::MasterConfig config = sim::SimulatedRobot::masterConfigFor(built.model, sim::SimParams());
  ASSERT_EQ(master::validate(config), "");
  master::CanMaster master(config, *bus);

  // 100 Hz master (SYNC + RPDO1 every 10 ms, well inside the 100 ms watchdog).
  const double vx = 0.3;
  WheelVector rim(3);
  inverseKinematics(built.model, Twist(vx, 0.0, 0.0), rim);
  double rim_mps[3] = {0.0, 0.0, 0.0};
  bool enabled = false;
  nav_msgs::Odometry start, end;
  auto next = std::chrono::steady_clock::now();
  const auto wall_start = next;
  for (int k = 0; k < 1000; ++k) {  // at most 10 s wall
    const double now_s = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    master.poll(now_s);
    master.sendCycle(now_s, rim_mps);
    if (!enabled && master.allOperational()) {
      enabled = true;
      for (int i = 0; i < 3; ++i) rim_mps[i] = rim(i);
    }
    const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    if (enabled && start.header.stamp.isZero() && since > 1.5) {
      std::lock_guard<std::mutex> lock(g_mutex);
      start = g_odom;  // after 1.5 s the wheels have settled at the reference
    }
    if (!start.header.stamp.isZero()) {
      std::lock_guard<std::mutex> lock(g_mutex);
      if ((g_odom.header.stamp - start.header.stamp).toSec() >= 2.0) {
        end = g_odom;
        break;
      }
    }
    next += std::chrono::milliseconds(10);
    std::this_thread::sleep_until(next);
  }
  ASSERT_TRUE(enabled) << "amplifiers did not reach Operation enabled";
  ASSERT_FALSE(end.header.stamp.isZero()) << "no 2 s of ground truth while driving";
  const double dt = (end.header.stamp - start.header.stamp).toSec();
  const double dx = end.pose.pose.position.x - start.pose.pose.position.x;
  const double dy = end.pose.pose.position.y - start.pose.pose.position.y;
  EXPECT_NEAR(dx, vx * dt, 0.03 * vx * dt) << "dt " << dt;
  EXPECT_NEAR(dy, 0.0, 0.01);
  EXPECT_NEAR(end.twist.twist.linear.x, vx, 0.02);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(master.wheel(i).emcy_count, 0u) << "wheel " << i + 1;
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "kiwi_sim_rostest");
  ros::NodeHandle nh;
  ros::Subscriber clock_sub = nh.subscribe("/clock", 100, onClock);
  ros::Subscriber odom_sub = nh.subscribe("sim/ground_truth", 100, onOdom);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  const int result = RUN_ALL_TESTS();
  spinner.stop();
  return result;
}

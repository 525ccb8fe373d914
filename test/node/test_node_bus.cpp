// kiwi_controller_node against three firmware amplifiers on a userspace CAN bus: frames
// decoded and checked against the core limiter, NaN rejection, timeout stop, fault stop
// and recovery. Time-outs use the wall clock.
#include "kiwi_controller/Limits.h"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/node/controller_params.hpp"
#include "kiwi_controller/sim/amplifier_bank.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>

#include <cmath>
#include <deque>
#include <mutex>

using namespace kiwi_controller;

namespace {

std::mutex g_mutex;
std::deque<kiwi_controller::Limits> g_limits;
nav_msgs::Odometry g_odom;
std::string g_bus_summary;
int g_bus_level = -1;

void onLimits(const kiwi_controller::Limits::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  g_limits.push_back(*m);
  if (g_limits.size() > 3000) g_limits.pop_front();
}
void onOdom(const nav_msgs::Odometry::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  g_odom = *m;
}
void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  for (const auto& s : m->status)
    if (s.name.find("CAN bus") != std::string::npos) {
      g_bus_level = s.level;
      g_bus_summary = s.message;
    }
}

struct Fixture : ::testing::Test {
  static void SetUpTestSuite() {
    ros::NodeHandle nh, pnh("~");
    std::string interface;
    pnh.getParam("can_interface", interface);
    std::string error;
    std::unique_ptr<can::Transport> transport = can::openTransport(interface, &error);
    ASSERT_TRUE(transport) << interface << ": " << error;
    amps = sim::RealtimeAmplifierBank::start(sim::firmwareReferenceBank(3), std::move(transport), &error).release();
    ASSERT_TRUE(amps) << error;
    cmd = new ros::Publisher(nh.advertise<geometry_msgs::Twist>("cmd_vel", 10));
    subs.push_back(nh.subscribe("kiwi_controller/limits", 3000, onLimits));
    subs.push_back(nh.subscribe("odom", 10, onOdom));
    subs.push_back(nh.subscribe("diagnostics", 10, onDiagnostics));
    spinner = new ros::AsyncSpinner(1);
    spinner->start();
    // The node's robot: the URDF plus controller.yaml with the test's motor.
    RobotParamsResult robot = loadRobotParams(nh, ros::NodeHandle("/kiwi_controller"),
                                              {"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"}, "base_link");
    ASSERT_TRUE(robot.ok()) << robot.error;
    model = new RobotModel(buildRobotModel(robot.params).model);
  }
  static void publish(double vx, double vy, double wz, double seconds, double rate_hz = 50) {
    geometry_msgs::Twist t;
    t.linear.x = vx;
    t.linear.y = vy;
    t.angular.z = wz;
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
    while (ros::WallTime::now() < end) {
      cmd->publish(t);
      ros::WallDuration(1.0 / rate_hz).sleep();
    }
  }
  static kiwi_controller::Limits lastLimits() {
    std::lock_guard<std::mutex> l(g_mutex);
    return g_limits.empty() ? kiwi_controller::Limits() : g_limits.back();
  }
  static sim::RealtimeAmplifierBank* amps;
  static ros::Publisher* cmd;
  static std::vector<ros::Subscriber> subs;
  static ros::AsyncSpinner* spinner;
  static RobotModel* model;
};
sim::RealtimeAmplifierBank* Fixture::amps = nullptr;
ros::Publisher* Fixture::cmd = nullptr;
std::vector<ros::Subscriber> Fixture::subs;
ros::AsyncSpinner* Fixture::spinner = nullptr;
RobotModel* Fixture::model = nullptr;

bool waitFor(double seconds, const std::function<bool()>& done) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < end) {
    if (done()) return true;
    ros::WallDuration(0.01).sleep();
  }
  return false;
}

}  // namespace

TEST_F(Fixture, DrivesWithTheCoreLimitersReferences) {
  ASSERT_TRUE(waitFor(20.0, [] { return cmd->getNumSubscribers() > 0 && !g_limits.empty(); }));
  ros::WallDuration(1.0).sleep();  // the drives enable
  publish(0.3, 0.1, 0.2, 3.0);
  // Same inputs → same outputs: every published cycle re-run through the core limiter.
  LimiterWorkspace ws(*model);
  LimiterOutput out;
  std::deque<kiwi_controller::Limits> limits;
  {
    std::lock_guard<std::mutex> l(g_mutex);
    limits = g_limits;
  }
  ASSERT_GT(limits.size(), 200u);
  int checked = 0;
  for (const auto& m : limits) {
    LimiterInput in;
    in.requested_twist = {m.requested_twist.x, m.requested_twist.y, m.requested_twist.z};
    in.measured_twist = {m.measured_twist.x, m.measured_twist.y, m.measured_twist.z};
    in.dt_s = 0.01;
    limiterStep(*model, in, ws, out);
    EXPECT_NEAR(out.limited_twist.x(), m.limited_twist.x, 1e-9);
    EXPECT_NEAR(out.limited_twist.y(), m.limited_twist.y, 1e-9);
    EXPECT_NEAR(out.limited_twist.z(), m.limited_twist.z, 1e-9);
    ++checked;
  }
  EXPECT_GT(checked, 200);
  const kiwi_controller::Limits last = lastLimits();
  EXPECT_NEAR(last.limited_twist.x, 0.3, 1e-9);
  EXPECT_NEAR(last.limited_twist.y, 0.1, 1e-9);
  EXPECT_NEAR(last.limited_twist.z, 0.2, 1e-9);
  // Odometry moved forward and left and turned (amplifiers without a robot body: the
  // pose is what the encoders say).
  std::lock_guard<std::mutex> l(g_mutex);
  EXPECT_GT(g_odom.twist.twist.linear.x, 0.25);
  EXPECT_NEAR(g_odom.twist.twist.angular.z, 0.2, 0.03);
  EXPECT_EQ(g_odom.header.frame_id, "odom");
  EXPECT_EQ(g_odom.child_frame_id, "base_link");
}

TEST_F(Fixture, RejectsNaNAndHoldsTheLastGoodCommand) {
  publish(0.2, 0.0, 0.0, 1.5);
  geometry_msgs::Twist bad;
  bad.linear.x = std::nan("");
  for (int k = 0; k < 10; ++k) {
    cmd->publish(bad);
    ros::WallDuration(0.02).sleep();
  }
  const kiwi_controller::Limits m = lastLimits();
  EXPECT_NEAR(m.requested_twist.x, 0.2, 1e-12);
  EXPECT_NEAR(m.limited_twist.x, 0.2, 1e-9);
  bad.linear.x = 50.0;  // absurd: > 10 × 1.155 m/s
  cmd->publish(bad);
  ros::WallDuration(0.1).sleep();
  EXPECT_NEAR(lastLimits().requested_twist.x, 0.2, 1e-12);
}

TEST_F(Fixture, StaleCommandStopsTheRobot) {
  publish(0.3, 0.0, 0.0, 1.0);
  const ros::WallTime last = ros::WallTime::now();
  ASSERT_TRUE(waitFor(2.0, [] { return lastLimits().requested_twist.x == 0.0; }));
  const double stop_after_s = (ros::WallTime::now() - last).toSec();
  EXPECT_GT(stop_after_s, 0.45);
  EXPECT_LT(stop_after_s, 0.7);
  ASSERT_TRUE(waitFor(2.0, [] { return std::abs(lastLimits().limited_twist.x) < 1e-12; }));
}

TEST_F(Fixture, AmplifierFaultStopsAndDrivingResumesAfterRecoveryAndAFreshCommand) {
  publish(0.3, 0.0, 0.0, 1.0);
  amps->with([](sim::AmplifierBank& a) {
    a.overrideCurrentSensor(0, 10.0f);
    // No robot body couples these motors; the damping stands in for the floor dragging
    // the unpowered wheel along (30 ms), else it would coast for half a minute.
    a.rotor(0).viscous_Nm_s_per_rad = 1e-3;
  });
  std::thread keep([] { publish(0.3, 0.0, 0.0, 2.0); });  // commands keep coming
  const bool error = waitFor(2.0, [] {
    std::lock_guard<std::mutex> l(g_mutex);
    return g_bus_level == diagnostic_msgs::DiagnosticStatus::ERROR;
  });
  keep.join();
  EXPECT_TRUE(error);
  {
    std::lock_guard<std::mutex> l(g_mutex);
    EXPECT_NE(g_bus_summary.find("wheel 1 (node 1)"), std::string::npos) << g_bus_summary;
  }
  EXPECT_EQ(lastLimits().requested_twist.x, 0.0);
  // Braking at the limiter's deceleration, not a jump: it takes a few hundred ms.
  EXPECT_TRUE(waitFor(2.0, [] { return std::abs(lastLimits().limited_twist.x) < 1e-12; }));
  amps->with([](sim::AmplifierBank& a) { a.releaseCurrentSensor(0); });
  ASSERT_TRUE(waitFor(3.0, [] {
    std::lock_guard<std::mutex> l(g_mutex);
    return g_bus_level == diagnostic_msgs::DiagnosticStatus::OK;
  }));
  ros::WallDuration(0.3).sleep();
  EXPECT_EQ(lastLimits().requested_twist.x, 0.0);  // no fresh command yet
  publish(0.3, 0.0, 0.0, 1.0);
  EXPECT_NEAR(lastLimits().requested_twist.x, 0.3, 1e-12);
  EXPECT_GT(lastLimits().limited_twist.x, 0.1);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "kiwi_node_bus_test");
  ros::NodeHandle nh;
  const int rc = RUN_ALL_TESTS();
  ros::shutdown();
  std::_Exit(rc);
}

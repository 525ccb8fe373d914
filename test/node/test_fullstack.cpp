// The whole stack (test/node/fullstack.test): kiwi_sim + kiwi_controller_node (+
// robot_state_publisher) from launch/simulated_robot.launch on a userspace CAN bus. The test listens on
// its own endpoint of that bus and decodes the node's RPDO1 frames with kiwi_canopen.h:
//  - references against the core limiter (J · limited twist in the node's wire scaling),
//    every reference within the rated wheel speed, a feasible command exactly J · twist;
//  - odometry against sim/ground_truth after driving with turning;
//  - cmd_vel timeout → stop within the braking distance the core predicts;
//  - NaN/Inf commands rejected, the last good command held, everything finite;
//  - joint_states, the wheels' TF, and the phase-space markers (only while subscribed).
// Every wait is on a condition with a wall-clock time-out (ros::WallTime).
#include "kiwi_controller/Limits.h"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/node/controller_params.hpp"
#include "kiwi_protocol/kiwi_canopen.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <atomic>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <mutex>
#include <set>
#include <thread>

using namespace kiwi_controller;

namespace {

constexpr double kControlPeriod_s = 0.01;  // fullstack.test: control_rate_hz 100

struct Stamped {
  double stamp_s;  // header stamp (ROS time = wall time here)
  double x, y, yaw, vx, vy, wz;
};
// One control cycle on the bus: the three RPDO1 target velocities before a SYNC.
struct Cycle {
  double wall_s;
  std::int32_t mrad_s[3];
  std::uint16_t controlword[3];
};

std::mutex g_mutex;
std::deque<kiwi_controller::Limits> g_limits;
std::deque<Stamped> g_gt, g_odom;
std::deque<Cycle> g_cycles;
sensor_msgs::JointState g_joints;
int g_joint_messages = 0;
std::deque<visualization_msgs::MarkerArray> g_markers;
double g_phase_space_published = -1;  // the node's own counter, from /diagnostics
int g_diagnostics = 0;                // control-loop statuses received

double yawOf(const geometry_msgs::Quaternion& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}
Stamped fromOdom(const nav_msgs::Odometry& m) {
  return {m.header.stamp.toSec(), m.pose.pose.position.x, m.pose.pose.position.y, yawOf(m.pose.pose.orientation),
          m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z};
}
template <class T>
void pushBounded(std::deque<T>& q, const T& v, std::size_t n = 20000) {
  q.push_back(v);
  if (q.size() > n) q.pop_front();
}

void onLimits(const kiwi_controller::Limits::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  pushBounded(g_limits, *m);
}
void onGroundTruth(const nav_msgs::Odometry::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  pushBounded(g_gt, fromOdom(*m));
}
void onOdom(const nav_msgs::Odometry::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  pushBounded(g_odom, fromOdom(*m));
}
void onJoints(const sensor_msgs::JointState::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  g_joints = *m;
  ++g_joint_messages;
}
void onMarkers(const visualization_msgs::MarkerArray::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  pushBounded(g_markers, *m, 100);
}
void onDiagnostics(const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
  std::lock_guard<std::mutex> l(g_mutex);
  for (const auto& s : m->status)
    if (s.name.find("control loop") != std::string::npos)
      for (const auto& kv : s.values)
        if (kv.key == "phase-space messages published") {
          g_phase_space_published = std::stod(kv.value);
          ++g_diagnostics;
        }
}

bool waitFor(double seconds, const std::function<bool()>& done) {
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < end) {
    if (done()) return true;
    ros::WallDuration(0.005).sleep();
  }
  return done();
}

// Publishes the current command at 50 Hz until stopped (a teleop would do the same).
class CommandStream {
 public:
  explicit CommandStream(ros::Publisher& pub) : pub_(pub), thread_([this] { run(); }) {}
  ~CommandStream() {
    quit_ = true;
    thread_.join();
  }
  void set(double vx, double vy, double wz) {
    std::lock_guard<std::mutex> l(m_);
    cmd_.linear.x = vx;
    cmd_.linear.y = vy;
    cmd_.angular.z = wz;
    active_ = true;
  }
  void setRaw(const geometry_msgs::Twist& t) {
    std::lock_guard<std::mutex> l(m_);
    cmd_ = t;
    active_ = true;
  }
  /// Stops publishing; returns the wall time of the last message sent.
  std::size_t sent() {
    std::lock_guard<std::mutex> l(m_);
    return sent_;
  }
  double silence() {
    std::lock_guard<std::mutex> l(m_);
    active_ = false;
    return last_sent_s_;
  }

 private:
  void run() {
    while (!quit_) {
      {
        std::lock_guard<std::mutex> l(m_);
        if (active_) {
          pub_.publish(cmd_);
          last_sent_s_ = ros::WallTime::now().toSec();
          ++sent_;
        }
      }
      ros::WallDuration(0.02).sleep();
    }
  }
  ros::Publisher& pub_;
  std::mutex m_;
  geometry_msgs::Twist cmd_;
  bool active_ = false;
  double last_sent_s_ = -1;
  std::size_t sent_ = 0;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

struct Fixture : ::testing::Test {
  static void SetUpTestSuite() {
    ros::NodeHandle nh, pnh("~");
    std::string interface;
    ASSERT_TRUE(pnh.getParam("can_interface", interface));
    std::string error;
    bus = can::openTransport(interface, &error).release();
    ASSERT_NE(bus, nullptr) << error;
    cmd_pub = new ros::Publisher(nh.advertise<geometry_msgs::Twist>("cmd_vel", 10));
    stream = new CommandStream(*cmd_pub);
    subs.push_back(nh.subscribe("kiwi_controller/limits", 1000, onLimits));
    subs.push_back(nh.subscribe("sim/ground_truth", 1000, onGroundTruth));
    subs.push_back(nh.subscribe("odom", 1000, onOdom));
    subs.push_back(nh.subscribe("joint_states", 10, onJoints));
    subs.push_back(nh.subscribe("diagnostics", 10, onDiagnostics));
    tf_buffer = new tf2_ros::Buffer;
    tf_listener = new tf2_ros::TransformListener(*tf_buffer);
    spinner = new ros::AsyncSpinner(2);
    spinner->start();
    // The node's parameters and robot, read the way the node reads them.
    const ros::NodeHandle node_ns("/kiwi_controller");
    ASSERT_TRUE(waitFor(20.0, [&] { return node_ns.hasParam("control_rate_hz"); }));
    const NodeParamsResult node = loadNodeParams(node_ns);
    ASSERT_TRUE(node.ok()) << node.errors.front();
    const RobotParamsResult robot = loadRobotParams(nh, node_ns, node.params.wheel_joints, node.params.base_frame);
    ASSERT_TRUE(robot.ok()) << robot.error;
    model = new RobotModel(buildRobotModel(robot.params).model);
    master_config = new master::MasterConfig(makeMasterConfig(node.params, model->params));
    cmd_vel_timeout_s = node.params.drive.cmd_vel_timeout_s;
    reader = new std::thread(readBus);  // decodes with master_config's node ids
    // Up: the drives enabled and a first command driven.
    ASSERT_TRUE(waitFor(20.0, [] { return cmd_pub->getNumSubscribers() > 0 && !limits().empty(); }));
  }
  static void TearDownTestSuite() {
    delete stream;
    stop_reader = true;
    if (reader) reader->join();
  }

  static void readBus() {
    Cycle current{};
    bool seen[3] = {false, false, false};
    while (!stop_reader) {
      kiwi_can_frame_t f;
      if (bus->receive(f, std::chrono::milliseconds(20)) != can::Status::kOk) continue;
      if (f.id == KIWI_CO_COB_SYNC && f.dlc == 0) {
        if (seen[0] && seen[1] && seen[2]) {
          current.wall_s = ros::WallTime::now().toSec();
          std::lock_guard<std::mutex> l(g_mutex);
          pushBounded(g_cycles, current);
        }
        seen[0] = seen[1] = seen[2] = false;
        continue;
      }
      if (kiwi_co_cob_function(f.id) != KIWI_CO_COB_RPDO1) continue;
      for (int i = 0; i < 3; ++i) {
        kiwi_co_rpdo1_t p;
        if (kiwi_co_rpdo1_decode(&f, master_config->node_ids[i], &p) == 0) {
          current.mrad_s[i] = p.target_velocity_mrad_s;
          current.controlword[i] = p.controlword;
          seen[i] = true;
        }
      }
    }
  }

  static std::deque<kiwi_controller::Limits> limits() {
    std::lock_guard<std::mutex> l(g_mutex);
    return g_limits;
  }
  static kiwi_controller::Limits lastLimits() {
    std::lock_guard<std::mutex> l(g_mutex);
    return g_limits.empty() ? kiwi_controller::Limits() : g_limits.back();
  }
  static std::deque<Cycle> cyclesSince(double wall_s) {
    std::lock_guard<std::mutex> l(g_mutex);
    std::deque<Cycle> out;
    for (const Cycle& c : g_cycles)
      if (c.wall_s >= wall_s) out.push_back(c);
    return out;
  }
  static Stamped lastOf(const std::deque<Stamped>& q) {
    std::lock_guard<std::mutex> l(g_mutex);
    return q.empty() ? Stamped{} : q.back();
  }
  /// The node's wire value for a rim speed: what CanMaster::sendCycle writes.
  static std::int32_t wire(int wheel, double rim_mps) {
    return kiwi_co_round_sat_i32(static_cast<float>(master_config->scaling[wheel].rimSpeedToMotorMradPerS(rim_mps)));
  }
  static void expectedWire(const Twist& twist, std::int32_t out[3]) {
    WheelVector rim = WheelVector::Zero(3);
    inverseKinematics(*model, twist, rim);
    for (int i = 0; i < 3; ++i) out[i] = wire(i, rim[i]);
  }
  static double maxWheelWire() { return std::abs(wire(0, model->params.wheels[0].max_rim_speed_mps)); }
  static bool limitedEquals(const Twist& t, double tol) {
    const kiwi_controller::Limits m = lastLimits();
    return std::abs(m.limited_twist.x - t.x()) < tol && std::abs(m.limited_twist.y - t.y()) < tol &&
           std::abs(m.limited_twist.z - t.z()) < tol;
  }
  static bool robotAtRest(double speed_mps) {
    const Stamped g = lastOf(g_gt);
    return std::hypot(g.vx, g.vy) < speed_mps && std::abs(g.wz) < 10 * speed_mps;
  }
  /// The core's stop from `twist`: the node's loop with a zero request, open loop (the
  /// measured twist is the last limited one while the wheels track). Path length and time.
  static void predictedStop(const Twist& twist, double& distance_m, double& time_s) {
    LimiterWorkspace ws(*model);
    LimiterInput in;
    LimiterOutput out;
    in.requested_twist = Twist::Zero();
    in.measured_twist = twist;
    in.dt_s = kControlPeriod_s;
    distance_m = 0;
    time_s = 0;
    for (int k = 0; k < 100000 && in.measured_twist.norm() > 1e-9; ++k) {
      limiterStep(*model, in, ws, out);
      distance_m += 0.5 * (std::hypot(in.measured_twist.x(), in.measured_twist.y()) +
                           std::hypot(out.limited_twist.x(), out.limited_twist.y())) * in.dt_s;
      in.measured_twist = out.limited_twist;
      time_s += in.dt_s;
    }
  }

  static can::Transport* bus;
  static std::thread* reader;
  static std::atomic<bool> stop_reader;
  static ros::Publisher* cmd_pub;
  static CommandStream* stream;
  static std::vector<ros::Subscriber> subs;
  static ros::AsyncSpinner* spinner;
  static tf2_ros::Buffer* tf_buffer;
  static tf2_ros::TransformListener* tf_listener;
  static RobotModel* model;
  static master::MasterConfig* master_config;
  static double cmd_vel_timeout_s;
};
can::Transport* Fixture::bus = nullptr;
std::thread* Fixture::reader = nullptr;
std::atomic<bool> Fixture::stop_reader{false};
ros::Publisher* Fixture::cmd_pub = nullptr;
CommandStream* Fixture::stream = nullptr;
std::vector<ros::Subscriber> Fixture::subs;
ros::AsyncSpinner* Fixture::spinner = nullptr;
tf2_ros::Buffer* Fixture::tf_buffer = nullptr;
tf2_ros::TransformListener* Fixture::tf_listener = nullptr;
RobotModel* Fixture::model = nullptr;
master::MasterConfig* Fixture::master_config = nullptr;
double Fixture::cmd_vel_timeout_s = 0.5;

}  // namespace

// A slow command the robot can follow: the limiter ramps to it, every step re-run through
// limiterStep gives the node's limited twist, its J · twist is on the bus, and once there
// every cycle's references are exactly J · command in the node's scaling.
TEST_F(Fixture, FeasibleCommandGivesTheCoreLimitersReferencesOnTheBus) {
  const Twist command(0.2, 0.05, 0.1);
  const double start_s = ros::WallTime::now().toSec();
  stream->set(command.x(), command.y(), command.z());
  ASSERT_TRUE(waitFor(15.0, [&] { return limitedEquals(command, 1e-9); })) << "limited twist never reached the command";
  const double reached_s = ros::WallTime::now().toSec();
  ASSERT_TRUE(waitFor(3.0, [&] { return cyclesSince(reached_s + 0.05).size() >= 50; }));

  std::int32_t expected[3];
  expectedWire(command, expected);
  int steady = 0;
  for (const Cycle& c : cyclesSince(reached_s + 0.05)) {
    for (int i = 0; i < 3; ++i) EXPECT_EQ(c.mrad_s[i], expected[i]) << "wheel " << i + 1;
    ++steady;
  }
  EXPECT_GE(steady, 50);

  // The ramp: each Limits re-run through the core, and its references found on the bus in
  // the cycles just before the message (the snapshot is taken after the frames are sent).
  const std::deque<Cycle> cycles = cyclesSince(start_s);
  LimiterWorkspace ws(*model);
  LimiterOutput out;
  int rerun = 0, on_bus = 0, moving = 0;
  for (const auto& m : limits()) {
    if (m.header.stamp.toSec() < start_s || m.header.stamp.toSec() > reached_s) continue;
    LimiterInput in;
    in.requested_twist = {m.requested_twist.x, m.requested_twist.y, m.requested_twist.z};
    in.measured_twist = {m.measured_twist.x, m.measured_twist.y, m.measured_twist.z};
    in.dt_s = kControlPeriod_s;
    limiterStep(*model, in, ws, out);
    EXPECT_NEAR(out.limited_twist.x(), m.limited_twist.x, 1e-9);
    EXPECT_NEAR(out.limited_twist.y(), m.limited_twist.y, 1e-9);
    EXPECT_NEAR(out.limited_twist.z(), m.limited_twist.z, 1e-9);
    ++rerun;
    if (std::hypot(m.limited_twist.x, m.limited_twist.y) < 1e-6) continue;  // before the drives are enabled
    ++moving;
    std::int32_t w[3];
    expectedWire({m.limited_twist.x, m.limited_twist.y, m.limited_twist.z}, w);
    for (const Cycle& c : cycles)
      if (std::abs(c.wall_s - m.header.stamp.toSec()) < 0.1 && c.mrad_s[0] == w[0] && c.mrad_s[1] == w[1] &&
          c.mrad_s[2] == w[2]) {
        ++on_bus;
        break;
      }
  }
  EXPECT_GE(rerun, 20);
  EXPECT_GE(moving, 5);
  EXPECT_EQ(on_bus, moving) << "Limits messages whose J * limited twist was not found among the RPDO1 frames";
}

// A request beyond the rated wheel speed (3 m/s; absurd only beyond 11.5 m/s): no reference
// on the bus exceeds max_wheel_speed, and the steady references sit on that boundary. Then
// cmd_vel stops: the node stops after cmd_vel_timeout_s, braking as the core predicts.
TEST_F(Fixture, FastCommandIsLimitedToTheWheelSpeedAndTimeoutBrakesAsPredicted) {
  const double start_s = ros::WallTime::now().toSec();
  stream->set(3.0, 0.0, 0.0);
  ASSERT_TRUE(waitFor(10.0, [] {
    const auto m = lastLimits();
    return m.limited_twist.x > 0.5 && std::abs(m.limited_twist.x - m.measured_twist.x) < 1e-9;  // saturated
  }));
  const double saturated_s = ros::WallTime::now().toSec();
  ASSERT_TRUE(waitFor(3.0, [&] { return cyclesSince(saturated_s + 0.05).size() >= 30; }));
  const double max_wire = maxWheelWire();
  int largest = 0;
  for (const Cycle& c : cyclesSince(start_s))
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::abs(c.mrad_s[i]), max_wire + 1) << "wheel " << i + 1;
      largest = std::max(largest, std::abs(c.mrad_s[i]));
    }
  EXPECT_GE(largest, max_wire - 1) << "the references should reach the rated wheel speed";
  const kiwi_controller::Limits sat = lastLimits();
  EXPECT_NEAR(sat.limited_twist.y, 0.0, 1e-9);  // the direction is kept
  EXPECT_NEAR(sat.limited_twist.z, 0.0, 1e-9);
  WheelVector rim = WheelVector::Zero(3);  // on the boundary of the velocity space: the fastest wheel at its rated speed
  inverseKinematics(*model, Twist(sat.limited_twist.x, sat.limited_twist.y, sat.limited_twist.z), rim);
  EXPECT_NEAR(rim.cwiseAbs().maxCoeff(), model->params.wheels[0].max_rim_speed_mps, 1e-6);

  // The time-out.
  const double last_cmd_s = stream->silence();
  ASSERT_TRUE(waitFor(2.0, [] { return lastLimits().requested_twist.x == 0.0; }));
  kiwi_controller::Limits before, first_stop;
  {
    std::lock_guard<std::mutex> l(g_mutex);
    for (std::size_t k = 1; k < g_limits.size(); ++k)
      if (g_limits[k].requested_twist.x == 0.0 && g_limits[k - 1].requested_twist.x != 0.0) {
        before = g_limits[k - 1];
        first_stop = g_limits[k];
      }
  }
  const double stop_request_after_s = first_stop.header.stamp.toSec() - last_cmd_s;
  EXPECT_GT(stop_request_after_s, cmd_vel_timeout_s - 0.02);
  EXPECT_LT(stop_request_after_s, cmd_vel_timeout_s + 0.1);
  double predicted_m, predicted_s;
  predictedStop({before.limited_twist.x, before.limited_twist.y, before.limited_twist.z}, predicted_m, predicted_s);
  EXPECT_GT(predicted_m, 0.2);  // a real braking ramp, not a jump

  ASSERT_TRUE(waitFor(5.0, [] { return robotAtRest(0.005); }));
  const double stopped_s = ros::WallTime::now().toSec();
  // Ground truth at the last driving cycle, and at rest.
  Stamped at_before{}, at_rest = lastOf(g_gt);
  {
    std::lock_guard<std::mutex> l(g_mutex);
    for (const Stamped& g : g_gt)
      if (g.stamp_s <= before.header.stamp.toSec()) at_before = g;
  }
  const double braking_m = std::hypot(at_rest.x - at_before.x, at_rest.y - at_before.y);
  // Margin: the amplifiers' velocity loops lag the braking references (~40 ms at 1.15 m/s)
  // and the ground truth is sampled every 10 ms (one sample at 1.15 m/s = 1.2 cm).
  const double margin_m = 0.06;
  EXPECT_LT(braking_m, predicted_m + margin_m) << "predicted " << predicted_m << " m";
  EXPECT_GT(braking_m, predicted_m - margin_m) << "predicted " << predicted_m << " m";
  // At rest within the predicted braking time + the time-out + 0.3 s (the loops settling
  // below 5 mm/s and the 5 ms poll of this test).
  EXPECT_LT(stopped_s - last_cmd_s, cmd_vel_timeout_s + predicted_s + 0.3)
      << "predicted braking time " << predicted_s << " s";
  std::printf("timeout stop: predicted %.4f m in %.2f s, ground truth %.4f m; at rest %.2f s after the last cmd_vel\n",
              predicted_m, predicted_s, braking_m, stopped_s - last_cmd_s);
  // Every reference of the whole braking within the rated wheel speed too.
  for (const Cycle& c : cyclesSince(last_cmd_s))
    for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(c.mrad_s[i]), max_wire + 1);
}

// Driving with turning, then stopping: the odometry's displacement (in its start frame)
// against the simulator's ground truth.
TEST_F(Fixture, OdometryFollowsGroundTruthWhileTurning) {
  ASSERT_TRUE(waitFor(5.0, [] { return robotAtRest(0.002); }));
  ASSERT_TRUE(waitFor(1.0, [] { return std::abs(lastOf(g_odom).vx) < 0.002; }));
  const Stamped odom0 = lastOf(g_odom), gt0 = lastOf(g_gt);
  stream->set(0.3, 0.1, 0.4);
  // About 4 s: until the robot has turned 1.6 rad.
  ASSERT_TRUE(waitFor(8.0, [&] { return std::abs(lastOf(g_gt).yaw - gt0.yaw) > 1.6; }));
  stream->set(0.0, 0.0, 0.0);  // an explicit stop (the limiter's deceleration)
  ASSERT_TRUE(waitFor(5.0, [] { return robotAtRest(0.002); }));
  ASSERT_TRUE(waitFor(1.0, [] {
    const Stamped o = lastOf(g_odom);
    return std::hypot(o.vx, o.vy) < 0.002 && std::abs(o.wz) < 0.01;
  }));
  const Stamped odom1 = lastOf(g_odom), gt1 = lastOf(g_gt);
  auto local = [](const Stamped& a, const Stamped& b, double& dx, double& dy) {
    const double c = std::cos(a.yaw), s = std::sin(a.yaw);
    dx = c * (b.x - a.x) + s * (b.y - a.y);
    dy = -s * (b.x - a.x) + c * (b.y - a.y);
  };
  double odx, ody, gdx, gdy;
  local(odom0, odom1, odx, ody);
  local(gt0, gt1, gdx, gdy);
  const double path_m = std::hypot(gdx, gdy);
  const double error_m = std::hypot(odx - gdx, ody - gdy);
  const double yaw_error = std::remainder((odom1.yaw - odom0.yaw) - (gt1.yaw - gt0.yaw), 2 * M_PI);
  std::printf("odometry: ground-truth displacement %.4f m, turned %.4f rad; odometry error %.4f m, %.5f rad\n",
              path_m, gt1.yaw - gt0.yaw, error_m, yaw_error);
  EXPECT_GT(path_m, 0.6);                            // it did drive (≈ 0.316 m/s · 4 s on an arc)
  EXPECT_GT(std::abs(gt1.yaw - gt0.yaw), 1.6);       // and turn
  EXPECT_LT(error_m, 0.01);                          // 1 cm over the arc (measured 0.4 mm)
  EXPECT_LT(std::abs(yaw_error), 0.01);              // 0.6° (measured 1e-4 rad)
}

// NaN and ±Inf in any field: rejected; the last good command holds (within the time-out),
// the limiter's outputs and the wheel references stay finite and equal J · good command.
TEST_F(Fixture, NonFiniteCommandsAreRejectedAndTheLastGoodCommandHolds) {
  const Twist good(0.15, 0.0, 0.0);
  stream->set(good.x(), good.y(), good.z());
  ASSERT_TRUE(waitFor(10.0, [&] { return limitedEquals(good, 1e-9); }));
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const double bad_values[][3] = {{nan, 0, 0}, {0, inf, 0}, {0, 0, -inf}, {nan, nan, nan}, {inf, -inf, inf}};
  const double bad_start_s = ros::WallTime::now().toSec();
  // 5 kinds × 3 messages at 50 Hz ≈ 0.3 s of nothing but bad commands (< cmd_vel_timeout_s).
  for (const auto& b : bad_values) {
    geometry_msgs::Twist t;
    t.linear.x = b[0];
    t.linear.y = b[1];
    t.angular.z = b[2];
    stream->setRaw(t);
    // Three 50 Hz messages of each kind have gone out.
    const std::size_t sent = stream->sent();
    ASSERT_TRUE(waitFor(1.0, [&] { return stream->sent() >= sent + 3; }));
  }
  const double bad_end_s = ros::WallTime::now().toSec();
  stream->set(good.x(), good.y(), good.z());
  ASSERT_TRUE(waitFor(1.0, [&] {
    const auto m = limits();
    return !m.empty() && m.back().header.stamp.toSec() > bad_end_s + 0.05;
  }));
  int checked = 0;
  for (const auto& m : limits()) {
    const double t = m.header.stamp.toSec();
    if (t < bad_start_s || t > bad_end_s + 0.05) continue;
    EXPECT_EQ(m.requested_twist.x, good.x());
    EXPECT_EQ(m.requested_twist.y, good.y());
    EXPECT_EQ(m.requested_twist.z, good.z());
    for (double v : {m.limited_twist.x, m.limited_twist.y, m.limited_twist.z, m.limited_accel.x, m.limited_accel.y,
                     m.limited_accel.z, m.measured_twist.x, m.measured_twist.y, m.measured_twist.z})
      EXPECT_TRUE(std::isfinite(v));
    EXPECT_NEAR(m.limited_twist.x, good.x(), 1e-9);
    ++checked;
  }
  EXPECT_GE(checked, 20);  // 0.35 s at 100 Hz, less skipped snapshots
  std::int32_t expected[3];
  expectedWire(good, expected);
  int cycles = 0;
  for (const Cycle& c : cyclesSince(bad_start_s)) {
    for (int i = 0; i < 3; ++i) EXPECT_EQ(c.mrad_s[i], expected[i]);
    ++cycles;
  }
  EXPECT_GE(cycles, 25);
  stream->set(0.0, 0.0, 0.0);
}

// joint_states for the URDF's wheel joints (encoder angles), robot_state_publisher's wheel
// frames, and kiwi_controller/phase_space: in base_link, all nine phase-space namespaces and
// the CoG's (live mass properties), at
// phase_space_rate_hz (5) while subscribed, and not built at all without a subscriber.
TEST_F(Fixture, JointStatesWheelFramesAndPhaseSpaceMarkers) {
  ASSERT_TRUE(waitFor(5.0, [] {
    std::lock_guard<std::mutex> l(g_mutex);
    return g_joint_messages > 10;
  }));
  {
    std::lock_guard<std::mutex> l(g_mutex);
    ASSERT_EQ(g_joints.name.size(), 3u);
    EXPECT_EQ(g_joints.name[0], "wheel_1_joint");
    EXPECT_EQ(g_joints.name[1], "wheel_2_joint");
    EXPECT_EQ(g_joints.name[2], "wheel_3_joint");
    ASSERT_EQ(g_joints.position.size(), 3u);
    double turned = 0;
    for (double p : g_joints.position) {
      EXPECT_TRUE(std::isfinite(p));
      turned += std::abs(p);
    }
    EXPECT_GT(turned, 1.0) << "the wheels have turned by now";  // metres driven / 0.05 m radius
  }
  for (const char* frame : {"wheel_1", "wheel_2", "wheel_3"}) {
    std::string error;
    EXPECT_TRUE(waitFor(5.0, [&] { return tf_buffer->canTransform("base_link", frame, ros::Time(0), &error); }))
        << frame << ": " << error;
  }

  ros::NodeHandle nh;
  ASSERT_TRUE(waitFor(5.0, [] { return g_phase_space_published >= 0; }));
  const double before = g_phase_space_published;
  {
    // Nobody subscribed so far: nothing built.
    EXPECT_EQ(before, 0.0);
    ros::Subscriber sub = nh.subscribe("kiwi_controller/phase_space", 10, onMarkers);
    ASSERT_TRUE(waitFor(5.0, [] {
      std::lock_guard<std::mutex> l(g_mutex);
      return !g_markers.empty();
    }));
    const double first_s = ros::WallTime::now().toSec();
    std::size_t first_count;
    {
      std::lock_guard<std::mutex> l(g_mutex);
      first_count = g_markers.size();
    }
    ASSERT_TRUE(waitFor(5.0, [&] {
      std::lock_guard<std::mutex> l(g_mutex);
      return g_markers.size() >= first_count + 10;
    }));
    std::lock_guard<std::mutex> l(g_mutex);
    const double rate_hz = (g_markers.size() - first_count) / (ros::WallTime::now().toSec() - first_s);
    EXPECT_GT(rate_hz, 4.0);
    EXPECT_LT(rate_hz, 6.0);
    std::set<std::string> ns;
    for (const auto& m : g_markers.back().markers) {
      EXPECT_EQ(m.header.frame_id, "base_link");
      ns.insert(m.ns);
    }
    EXPECT_EQ(ns.size(), 10u);
    EXPECT_EQ(ns.count("cog"), 1u);
  }
  // Unsubscribed: the node stops building (its counter in /diagnostics stays put).
  // The diagnostics come once a second (diagnostic_period): take the count one report after
  // unsubscribing, then two more reports later (≥ 2 s, 10 builds at 5 Hz had it gone on).
  auto reports = [] {
    std::lock_guard<std::mutex> l(g_mutex);
    return g_diagnostics;
  };
  const int r0 = reports();
  ASSERT_TRUE(waitFor(3.0, [&] { return reports() >= r0 + 1; }));
  const double after_unsubscribe = g_phase_space_published;
  const int r1 = reports();
  ASSERT_TRUE(waitFor(4.0, [&] { return reports() >= r1 + 2; }));
  EXPECT_LE(g_phase_space_published - after_unsubscribe, 1.0);  // at most one in flight
  EXPECT_GT(after_unsubscribe, 10.0);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "kiwi_fullstack_test");
  ros::NodeHandle nh;
  const int rc = RUN_ALL_TESTS();
  ros::shutdown();
  std::_Exit(rc);
}

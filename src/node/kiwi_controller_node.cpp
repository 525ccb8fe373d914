// kiwi_controller_node: cmd_vel → limiter → CAN wheel references; wheel feedback →
// odometry, limits, wheel states, diagnostics (docs/node.md). The wiring of ROS to the
// ROS-free pieces: the loop (src/loop), its cycle work (drive_cycle.cpp), the messages
// (messages.cpp) and the diagnostics (diagnostics.cpp).
//
// Threads:
//  - control loop (optionally SCHED_FIFO): loop::ControlLoop running node::DriveCycle —
//    CAN master poll → limiter → RPDO1s + SYNC, then a try-lock copy of the results into
//    the snapshot. No allocation, no ROS call, no blocking lock.
//  - publisher: at publish_rate_hz, copies the snapshot and publishes odom, tf,
//    wheel_states, joint_states, limits (at limits_publish_rate_hz) and runs the diagnostic
//    updater (its callbacks run inside update(), on this thread).
//  - phase space: at phase_space_rate_hz, only while kiwi_controller/phase_space has a
//    subscriber, copies the snapshot and builds the rviz markers (meshes: milliseconds and
//    allocations, so neither in the loop nor in the odometry publisher).
//  - ROS spinner: the cmd_vel callback validates and writes the lock-free CommandSlot; with
//    live_mass_properties the joint_states and payload callbacks (and a timer re-reading
//    the payloads' tf frames) compute the robot's mass properties, build the model and hand
//    it to the loop through the ModelHandoff (node/live_model.hpp): the loop switches
//    between two cycles, without a lock or an allocation.
#include "kiwi_controller/loop/control_loop.hpp"
#include "kiwi_controller/loop/realtime.hpp"
#include "kiwi_controller/loop/timing_report.hpp"
#include "kiwi_controller/node/controller_params.hpp"
#include "kiwi_controller/node/diagnostics.hpp"
#include "kiwi_controller/node/drive_cycle.hpp"
#include "kiwi_controller/node/live_model.hpp"
#include "kiwi_controller/urdf_model/urdf_tree.hpp"
#include "kiwi_controller/node/messages.hpp"
#include "kiwi_controller/phase_space/phase_space_markers.hpp"
#include "kiwi_controller/common/cli_help.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/InertiaStamped.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

using namespace kiwi_controller;

namespace {

// One warning per distinct line per second: a NaN and an unknown frame in the same second
// both reach the log; a flood of one bad message does not.
class LineThrottle {
 public:
  bool allow(const std::string& line, double now_s) {
    auto it = last_s_.find(line);
    if (it != last_s_.end() && now_s - it->second < 1.0) return false;
    if (last_s_.size() > 64) last_s_.clear();
    last_s_[line] = now_s;
    return true;
  }

 private:
  std::map<std::string, double> last_s_;
};

// What the mass-properties callbacks computed last, for diagnostics.
struct LiveStatus {
  bool enabled = false;
  RigidBody whole;
  double support_margin_m = 0.0;
  bool supported = true;
  std::string model_error;
  std::uint64_t updates = 0, rejected = 0;
  int payloads = 0;
};

class ControllerNode {
 public:
  ControllerNode(ros::NodeHandle& nh, const NodeParams& params, const master::MasterConfig& master_config,
                 const RobotModel& model, std::unique_ptr<can::Transport> transport,
                 std::vector<master::DriveIdentity> identities)
      : params_(params),
        model_(model),
        transport_(std::move(transport)),
        drive_(model_, master_config, params.drive, *transport_),
        loop_({params.drive.control_rate_hz, params.busy_wait_us * 1e-6}),
        identities_(std::move(identities)),
        odom_msg_(node::odometryTemplate(params)),
        tf_msg_(node::transformTemplate(params)),
        wheels_msg_(node::wheelStatesTemplate(model.wheel_count)),
        joints_msg_(node::jointStateTemplate(params, model.wheel_count)),
        limits_msg_(node::limitsTemplate(params, drive_.controller().workspace().velocity_space)) {
    odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 10);
    limits_pub_ = nh.advertise<kiwi_controller::Limits>("kiwi_controller/limits", 10);
    wheels_pub_ = nh.advertise<kiwi_controller::WheelStates>("kiwi_controller/wheel_states", 10);
    joints_pub_ = nh.advertise<sensor_msgs::JointState>("joint_states", 10);
    if (params_.phase_space_rate_hz > 0)
      phase_space_pub_ = nh.advertise<visualization_msgs::MarkerArray>("kiwi_controller/phase_space", 1);
    cmd_sub_ = nh.subscribe("cmd_vel", 1, &ControllerNode::onCommand, this, ros::TransportHints().tcpNoDelay());
    updater_.add("mass properties", [this](diagnostic_updater::DiagnosticStatusWrapper& st) { diagnoseMass(st); });
    updater_.setHardwareID(transport_->describe());
    updater_.add("control loop", [this](diagnostic_updater::DiagnosticStatusWrapper& st) {
      node::diagnoseLoop(loopDiagnostics(), st);
    });
    updater_.add("CAN bus", [this](diagnostic_updater::DiagnosticStatusWrapper& st) {
      node::diagnoseBus(diag_, transport_->describe(), transport_->stats(), st);
    });
    updater_.add("command", [this](diagnostic_updater::DiagnosticStatusWrapper& st) {
      node::diagnoseCommand(diag_, rejected_commands_.load(), st);
    });
    for (int i = 0; i < model_.wheel_count; ++i)
      updater_.add(node::wheelStatusName(i, master_config.node_ids[i]),
                   [this, i](diagnostic_updater::DiagnosticStatusWrapper& st) {
                     node::diagnoseWheel(diag_.wheels[i], st, i < int(identities_.size()) ? &identities_[i] : nullptr);
                   });
  }

  void enableRecommissioning(const master::CommissioningConfig& config,
                             const std::vector<master::DriveIdentity>& start_up) {
    drive_.enableRecommissioning(config, start_up);
  }

  /// Live mass properties from `tree` (the URDF's) and the payloads; before start().
  /// Returns "" or why the start-up model cannot be built.
  std::string enableLiveMassProperties(ros::NodeHandle& nh, const RobotParams& base, KinematicTree tree) {
    live_ = std::make_unique<node::LiveMassModel>(base, std::move(tree));
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_);
    const RigidBody whole = live_->whole(resolver());
    node::LiveModel& slot = handoff_.back();
    const std::string error = live_->fill(whole, slot);
    if (!error.empty()) return error;
    handoff_.publish();
    last_whole_ = whole;
    recordStatus(whole, slot, error);
    drive_.setModelHandoff(&handoff_);
    joint_states_sub_ = nh.subscribe("joint_states", 10, &ControllerNode::onJointStates, this);
    payload_sub_ = nh.subscribe("kiwi_controller/payload", 10, &ControllerNode::onPayload, this);
    // Payloads in moving frames: their poses re-read from tf.
    payload_timer_ = nh.createWallTimer(ros::WallDuration(0.1), [this](const ros::WallTimerEvent&) {
      if (live_->payloadCount() > 0) recompute();
    });
    std::lock_guard<std::mutex> lock(status_mutex_);
    status_.enabled = true;
    return {};
  }

  void start() {
    // Before the loop thread exists, so its stack and everything it touches is locked as it
    // is faulted in (MCL_FUTURE); a refusal (RLIMIT_MEMLOCK) is logged, the node runs on.
    if (params_.lock_memory) {
      const std::string why = loop::lockMemory();
      memory_locked_ = why.empty();
      if (!why.empty()) ROS_WARN("lock_memory: mlockall refused (%s); pages may fault in the loop", why.c_str());
    }
    loop_thread_ = std::thread([this] { controlLoop(); });
    publisher_thread_ = std::thread([this] { publisherLoop(); });
    if (params_.phase_space_rate_hz > 0) phase_space_thread_ = std::thread([this] { phaseSpaceLoop(); });
  }

  void stop() {
    running_ = false;
    if (loop_thread_.joinable()) loop_thread_.join();
    if (publisher_thread_.joinable()) publisher_thread_.join();
    if (phase_space_thread_.joinable()) phase_space_thread_.join();
    reportTiming();
  }

 private:
  void onCommand(const geometry_msgs::Twist::ConstPtr& msg) {
    const double now = loop::monotonicNow_s();
    const Twist twist(msg->linear.x, msg->linear.y, msg->angular.z);
    const master::DriveController& controller = drive_.controller();
    if (const char* why = controller.rejectCommand(twist)) {
      ++rejected_commands_;
      ROS_WARN_THROTTLE(1.0, "cmd_vel (%g, %g, %g) rejected: %s (bound: %g m/s, %g rad/s); holding the last good command",
                        twist.x(), twist.y(), twist.z(), why,
                        params_.drive.absurd_command_factor * controller.maxLinearSpeed_mps(),
                        params_.drive.absurd_command_factor * controller.maxAngularSpeed_radps());
      return;
    }
    drive_.commands().write(twist, now);
  }

  node::FrameResolver resolver() {
    return [this](const std::string& frame, Eigen::Isometry3d& pose, std::string& why) {
      if (frame == params_.base_frame) {
        pose = Eigen::Isometry3d::Identity();
        return true;
      }
      try {
        const geometry_msgs::TransformStamped t = tf_buffer_->lookupTransform(params_.base_frame, frame, ros::Time(0));
        const auto& r = t.transform.rotation;
        const auto& p = t.transform.translation;
        pose = Eigen::Isometry3d::Identity();
        pose.linear() = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
        pose.translation() = Eigen::Vector3d(p.x, p.y, p.z);
        return true;
      } catch (const tf2::TransformException& e) {
        why = e.what();
        for (char& c : why)
          if (c == '\n') c = ' ';
        return false;
      }
    };
  }

  void warnRejected(const std::string& line) {
    {
      std::lock_guard<std::mutex> lock(status_mutex_);
      ++status_.rejected;
    }
    if (throttle_.allow(line, loop::monotonicNow_s())) ROS_WARN("%s; the last good model holds", line.c_str());
  }

  void onJointStates(const ros::MessageEvent<const sensor_msgs::JointState>& event) {
    if (event.getPublisherName() == ros::this_node::getName()) return;  // our own wheels
    const sensor_msgs::JointState& msg = *event.getConstMessage();
    bool changed = false;
    const std::string error = live_->applyJointStates(msg.name, msg.position, changed);
    if (!error.empty()) return warnRejected(error);
    if (changed) recompute();
  }

  void onPayload(const geometry_msgs::InertiaStamped::ConstPtr& msg) {
    const geometry_msgs::Inertia& in = msg->inertia;
    RigidBody body;
    std::string error = node::payloadFromFields(in.m, Eigen::Vector3d(in.com.x, in.com.y, in.com.z), in.ixx, in.ixy,
                                                in.ixz, in.iyy, in.iyz, in.izz, body);
    if (error.empty()) error = live_->setPayload(msg->header.frame_id, body, resolver());
    if (!error.empty()) return warnRejected("kiwi_controller/payload: " + error);
    ROS_INFO("kiwi_controller/payload: %g kg in '%s' at (%g, %g, %g)", in.m, msg->header.frame_id.c_str(), in.com.x,
             in.com.y, in.com.z);
    recompute();
  }

  // The callbacks' thread (one spinner thread: one writer of the hand-off).
  void recompute() {
    const RigidBody whole = live_->whole(resolver());
    if (whole.mass_kg == last_whole_.mass_kg && whole.com_m == last_whole_.com_m &&
        whole.inertia_about_com_kgm2 == last_whole_.inertia_about_com_kgm2)
      return;
    last_whole_ = whole;
    node::LiveModel& slot = handoff_.back();
    const std::string error = live_->fill(whole, slot);
    const bool was_supported = status_.supported;
    handoff_.publish();
    recordStatus(whole, slot, error);
    if (!slot.supported && was_supported) ROS_ERROR("mass properties: %s; stopping, no driving until it is back", error.c_str());
    if (slot.supported && !was_supported) ROS_INFO("mass properties: the CoG is back inside the support polygon");
  }

  void recordStatus(const RigidBody& whole, const node::LiveModel& slot, const std::string& error) {
    {
      std::lock_guard<std::mutex> lock(status_mutex_);
      status_.whole = whole;
      status_.support_margin_m = slot.support_margin_m;
      status_.supported = slot.supported;
      status_.model_error = error;
      status_.payloads = live_->payloadCount();
      ++status_.updates;
    }
    std::lock_guard<std::mutex> lock(display_mutex_);
    display_model_ = std::make_shared<const RobotModel>(slot.model);
    display_version_ = slot.version;
  }

  void diagnoseMass(diagnostic_updater::DiagnosticStatusWrapper& st) {
    LiveStatus s;
    {
      std::lock_guard<std::mutex> lock(status_mutex_);
      s = status_;
    }
    const node::NodeSnapshot& snap = diag_;
    char line[256];
    if (!s.enabled) {
      st.summary(diagnostic_msgs::DiagnosticStatus::OK, "live mass properties off: the start-up model");
    } else if (!s.supported) {
      std::snprintf(line, sizeof line, "%s: stopped, no driving until it is back inside", s.model_error.c_str());
      st.summary(diagnostic_msgs::DiagnosticStatus::ERROR, line);
    } else {
      std::snprintf(line, sizeof line, "live: %.3f kg, CoG (%.4f, %.4f, %.4f) m, I_z %.4f kg m^2", s.whole.mass_kg,
                    s.whole.com_m.x(), s.whole.com_m.y(), s.whole.com_m.z(), s.whole.inertia_about_com_kgm2(2, 2));
      st.summary(diagnostic_msgs::DiagnosticStatus::OK, line);
    }
    st.add("model in use: mass [kg]", snap.mass_kg);
    st.add("model in use: CoG x, y, z [m]", std::to_string(snap.cog_m.x()) + ", " + std::to_string(snap.cog_m.y()) +
                                                ", " + std::to_string(snap.cog_m.z()));
    st.add("model in use: I_z [kg m^2]", snap.inertia_z_kgm2);
    st.add("model version", snap.model_version);
    st.add("support stop", snap.support_stop ? "yes" : "no");
    st.add("CoG margin to the support polygon [m]", s.support_margin_m);
    st.add("payloads", s.payloads);
    st.add("updates", s.updates);
    st.add("rejected inputs", s.rejected);
  }

  void controlLoop() {
    loop::RealtimeConfig config;
    config.priority = params_.realtime_priority;
    config.cpu = params_.loop_cpu;
    const loop::RealtimeStatus status = loop::enterRealtime(config);
    if (!status.fifo_error.empty())
      ROS_WARN("realtime_priority %d: SCHED_FIFO refused (%s); running with normal scheduling",
               params_.realtime_priority, status.fifo_error.c_str());
    if (!status.cpu_error.empty())
      ROS_WARN("loop_cpu %d: pinning refused (%s); the loop runs on any CPU", params_.loop_cpu, status.cpu_error.c_str());
    sched_fifo_ = status.sched_fifo;
    pinned_cpu_ = status.pinned_cpu;
    loop_.run(drive_, running_);
    drive_.park();
  }

  // One line per re-commissioning of a restarted drive, from the counters the loop keeps
  // (the loop itself does not log).
  void logRecommissioning(const node::NodeSnapshot& s) {
    if (!s.valid) return;
    for (int i = 0; i < s.wheel_count; ++i) {
      const master::WheelFeedback& w = s.wheels[i];
      if (w.recommissionings != recommissionings_logged_[i]) {
        recommissionings_logged_[i] = w.recommissionings;
        ROS_WARN("wheel %d (node %u) restarted while running: commissioned again (identity, heartbeat 0x1017, "
                 "PDO mapping), NMT start sent; %u re-commissioning(s) so far",
                 i + 1, static_cast<unsigned>(w.node_id), static_cast<unsigned>(w.recommissionings));
      }
      if (w.recommission_failures != failures_logged_[i]) {
        failures_logged_[i] = w.recommission_failures;
        ROS_ERROR("wheel %d (node %u) restarted while running and was not commissioned again, it stays in fault: %s",
                  i + 1, static_cast<unsigned>(w.node_id), w.recommission_error);
      }
    }
  }

  void publisherLoop() {
    master::PeriodicSchedule schedule(1.0 / params_.publish_rate_hz);
    const double limits_period = params_.limits_publish_rate_hz > 0 ? 1.0 / params_.limits_publish_rate_hz : 0.0;
    double last_limits_s = -1e9;
    node::NodeSnapshot s;
    while (running_ && ros::ok()) {
      schedule.waitNext();
      drive_.snapshots().read(s);
      diag_ = s;
      logRecommissioning(s);
      updater_.update();
      if (!s.valid) continue;
      // The cycle's steady-clock time as ROS time.
      const ros::Time stamp = ros::Time::now() - ros::Duration(loop::monotonicNow_s() - s.result.time_s);
      node::fillOdometry(s.odom, stamp, odom_msg_);
      odom_pub_.publish(odom_msg_);
      if (params_.publish_tf) {
        node::fillTransform(s.odom, stamp, tf_msg_);
        tf_.sendTransform(tf_msg_);
      }
      node::fillWheelStates(s, stamp, wheels_msg_);
      wheels_pub_.publish(wheels_msg_);
      node::fillJointState(s, model_, stamp, joints_msg_);
      joints_pub_.publish(joints_msg_);
      if (limits_pub_.getNumSubscribers() > 0 && s.result.time_s - last_limits_s >= limits_period - 1e-6) {
        node::fillLimits(s, stamp, limits_msg_);
        limits_pub_.publish(limits_msg_);
        last_limits_s = s.result.time_s;
      }
    }
  }

  // The phase-space markers at the latest cycle's state. Builds only while someone
  // subscribes; a blocking copy is fine here (the loop only try-locks).
  void phaseSpaceLoop() {
    master::PeriodicSchedule schedule(1.0 / params_.phase_space_rate_hz);
    std::shared_ptr<const RobotModel> display_model;
    std::uint64_t display_version = 0;
    {
      std::lock_guard<std::mutex> lock(display_mutex_);
      display_model = display_model_;
      display_version = display_version_;
    }
    if (!display_model) display_model = std::make_shared<const RobotModel>(model_);
    auto builder = std::make_unique<PhaseSpaceMarkerBuilder>(*display_model, params_.phase_space);
    visualization_msgs::MarkerArray markers;
    node::NodeSnapshot s;
    std::uint64_t last_cycles = 0;
    while (running_ && ros::ok()) {
      schedule.waitNext();
      if (phase_space_pub_.getNumSubscribers() == 0) continue;
      drive_.snapshots().read(s);
      if (!s.valid || s.cycles == last_cycles) continue;  // nothing new since the last build
      last_cycles = s.cycles;
      {
        // The spaces of the model in use: rebuilt when a new one arrived.
        std::lock_guard<std::mutex> lock(display_mutex_);
        if (display_model_ && display_version_ != display_version) {
          display_model = display_model_;
          display_version = display_version_;
          builder = std::make_unique<PhaseSpaceMarkerBuilder>(*display_model, params_.phase_space);
        }
      }
      const LimiterOutput& out = s.result.limiter;
      // The wheels' forces for the rate the limiter commanded, at the twist it started from.
      Eigen::Vector3d drive_N, load_N;
      wheelForces(*display_model, cogAcceleration(*display_model, s.result.measured_twist, out.limited_accel), drive_N,
                  load_N);
      // Stamp 0: rviz draws the markers at the latest odom → base_link it has. With the
      // cycle's own stamp they arrive before the tf of that cycle (tf goes out at
      // publish_rate_hz) and rviz reports the transform as an error until it catches up.
      const ros::Time stamp(0, 0);
      builder->build(s.result.measured_twist, s.result.requested_twist, out, drive_N, load_N, stamp, markers);
      appendCogMarkers(s.cog_m, !s.support_stop, params_.base_frame, stamp, markers);
      phase_space_pub_.publish(markers);
      phase_space_published_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  loop::RealtimeStatus realtimeStatus() const {
    loop::RealtimeStatus status;
    status.sched_fifo = sched_fifo_.load();
    status.pinned_cpu = pinned_cpu_.load();
    return status;
  }

  node::LoopDiagnostics loopDiagnostics() {
    node::LoopDiagnostics d;
    d.loop = loop_.stats().summary();
    d.target_rate_hz = params_.drive.control_rate_hz;
    d.measured_rate_hz = rate_meter_.update(d.loop.cycles, loop::monotonicNow_s());
    d.realtime = realtimeStatus();
    d.memory_locked = memory_locked_;
    d.busy_wait_us = params_.busy_wait_us;
    d.phase_space_published = phase_space_published_.load();
    return d;
  }

  void reportTiming() {
    std::fprintf(stderr, "%s\n", loop::timingSummary(loop_.stats(), params_.drive.control_rate_hz).c_str());
    if (params_.timing_report_path.empty()) return;
    loop::LoopRunInfo info;
    info.rate_hz = params_.drive.control_rate_hz;
    info.busy_wait_s = params_.busy_wait_us * 1e-6;
    info.memory_locked = memory_locked_;
    info.realtime = realtimeStatus();
    std::ofstream out(params_.timing_report_path);
    out << loop::timingReport(loop_.stats(), info).line() << "\n";
    if (!out) std::fprintf(stderr, "timing_report_path %s: could not be written\n", params_.timing_report_path.c_str());
  }

  NodeParams params_;
  const RobotModel& model_;
  std::unique_ptr<can::Transport> transport_;
  node::DriveCycle drive_;
  loop::ControlLoop loop_;
  std::atomic<bool> running_{true};
  std::atomic<std::uint64_t> rejected_commands_{0};
  bool memory_locked_ = false;  // written before the threads start
  std::atomic<bool> sched_fifo_{false};
  std::atomic<int> pinned_cpu_{-1};
  std::atomic<std::uint64_t> phase_space_published_{0};
  std::thread loop_thread_, publisher_thread_, phase_space_thread_;
  std::array<std::uint32_t, master::kMaxDrives> recommissionings_logged_{}, failures_logged_{};
  node::NodeSnapshot diag_;  // the publisher thread's copy its diagnostics describe
  node::CycleRateMeter rate_meter_;
  ros::Publisher odom_pub_, limits_pub_, wheels_pub_, joints_pub_, phase_space_pub_;
  ros::Subscriber cmd_sub_, joint_states_sub_, payload_sub_;
  ros::WallTimer payload_timer_;
  std::unique_ptr<node::LiveMassModel> live_;  // the callbacks' thread only
  node::ModelHandoff handoff_;
  RigidBody last_whole_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  LineThrottle throttle_;
  std::mutex status_mutex_;
  LiveStatus status_;
  std::mutex display_mutex_;
  std::shared_ptr<const RobotModel> display_model_;
  std::uint64_t display_version_ = 0;
  tf2_ros::TransformBroadcaster tf_;
  diagnostic_updater::Updater updater_;
  std::vector<master::DriveIdentity> identities_;  ///< from commissioning; empty without it
  nav_msgs::Odometry odom_msg_;
  geometry_msgs::TransformStamped tf_msg_;
  kiwi_controller::WheelStates wheels_msg_;
  sensor_msgs::JointState joints_msg_;
  kiwi_controller::Limits limits_msg_;
};

// One line on stderr and exit status 2: the start-up refusal the tests check.
[[noreturn]] void refuse(const std::string& line) {
  std::fprintf(stderr, "kiwi_controller_node: %s\n", line.c_str());
  ros::shutdown();
  std::exit(2);
}

const char* const kUsage =
    "usage: kiwi_controller_node [ROS remappings, e.g. __name:=kiwi_controller]\n"
    "  The kiwi drive's controller: cmd_vel through the limiter (the robot's velocity and\n"
    "  acceleration spaces: no wheel slip, no tip-over, motor torque) to the amplifiers' wheel\n"
    "  references over CAN; their feedback to odometry, limits, wheel states, diagnostics.\n"
    "  in:  cmd_vel (geometry_msgs/Twist); with ~live_mass_properties: joint_states,\n"
    "       kiwi_controller/payload (geometry_msgs/InertiaStamped)\n"
    "  out: odom, tf odom -> base_link, joint_states, kiwi_controller/limits,\n"
    "       kiwi_controller/wheel_states, kiwi_controller/phase_space (rviz), /diagnostics\n"
    "  Private parameters (~can_interface, ~control_rate_hz, ~robot, ...): docs/node.md\n"
    "  \"Parameters\". With the simulator: roslaunch kiwi_controller simulated_robot.launch\n";

// Every line but the last, then the last as the refusal.
void refuseIfAny(const std::vector<std::string>& lines) {
  if (lines.empty()) return;
  for (std::size_t i = 0; i + 1 < lines.size(); ++i) std::fprintf(stderr, "kiwi_controller_node: %s\n", lines[i].c_str());
  refuse(lines.back());
}

}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;  // before ros::init: no master needed
  ros::init(argc, argv, "kiwi_controller");
  ros::NodeHandle nh, pnh("~");
  const std::string ns = pnh.getNamespace() + "/";

  const NodeParamsResult node = loadNodeParams(pnh);
  refuseIfAny(node.errors);
  std::vector<std::string> range_errors = validate(node.params);
  for (std::string& line : range_errors) line = ns + line;
  refuseIfAny(range_errors);
  const RobotParamsResult robot = loadRobotParams(nh, pnh, node.params.wheel_joints, node.params.base_frame);
  if (!robot.ok()) refuse(robot.error);
  const RobotModelResult built = buildRobotModel(robot.params);
  if (!built.ok()) refuse(built.error);
  if (!built.model.has_dynamics) refuse(pnh.resolveName("robot") + ": the node needs exactly three wheels");
  const RobotModel model = built.model;
  master::MasterConfig master_config = makeMasterConfig(node.params, model.params);
  const std::string master_error = validateMaster(master_config);
  if (!master_error.empty()) refuse(ns + master_error);
  const master::BusTrafficConfig traffic = makeBusTraffic(node.params, master_config);
  const std::string bus_load_error =
      master::checkBusLoad(traffic, node.params.can_bitrate_bps, node.params.can_bus_load_limit);
  if (!bus_load_error.empty()) refuse(ns + bus_load_error);

  for (const auto& line : node.log_lines) ROS_INFO("parameter %s", line.c_str());
  for (const auto& line : robot.log_lines) ROS_INFO("robot %s", line.c_str());

  std::string transport_error;
  std::unique_ptr<can::Transport> transport = can::openTransport(node.params.can_interface, &transport_error);
  if (!transport) refuse(pnh.resolveName("can_interface") + ": " + transport_error);
  ROS_INFO("CAN: %s, nodes %d/%d/%d, control %.0f Hz", transport->describe().c_str(), master_config.node_ids[0],
           master_config.node_ids[1], master_config.node_ids[2], node.params.drive.control_rate_hz);

  ROS_INFO("%s", master::describeBusLoad(traffic, node.params.can_bitrate_bps, node.params.can_bus_load_limit).c_str());

  // SDO identification and configuration, before the loop starts (never inside it).
  std::vector<master::DriveIdentity> identities;
  master::CommissioningConfig commissioning = node.params.commissioning;
  if (node.params.drive_commissioning) {
    commissioning.force_budget = traffic.force_budget;  // the PDO the budget needs is checked / mapped
    master::DriveCommissioner commissioner(master_config, commissioning);
    const auto steady_s = [] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    };
    const std::string error = master::runCommissioning(commissioner, *transport, steady_s);
    if (!error.empty()) refuse(error);
    for (int i = 0; i < commissioner.wheelCount(); ++i) {
      identities.push_back(commissioner.identity(i));
      ROS_INFO("drive %s", master::describeIdentity(master_config.node_ids[i], identities.back()).c_str());
    }
    for (const std::string& line : master::adoptRatedTorques(identities, master_config)) ROS_INFO("%s", line.c_str());
  } else {
    ROS_INFO("drive_commissioning false: the drives are not identified (no SDO)");
  }

  ControllerNode controller(nh, node.params, master_config, model, std::move(transport), identities);
  // A drive that boots again while the loop runs gets the same commissioning, in the loop.
  if (node.params.drive_commissioning) controller.enableRecommissioning(commissioning, identities);
  if (node.params.live_mass_properties) {
    std::string urdf_xml;
    nh.getParam("robot_description", urdf_xml);
    KinematicTree tree;
    if (!urdf_xml.empty()) {
      UrdfTreeResult t = kinematicTreeFromUrdf(urdf_xml, node.params.base_frame);
      if (t.ok()) tree = std::move(t.tree);
      else ROS_WARN("live_mass_properties: %s; only the payloads change the model", t.error.c_str());
    }
    const std::string error = controller.enableLiveMassProperties(nh, model.params, std::move(tree));
    if (!error.empty()) refuse(pnh.resolveName("live_mass_properties") + ": the start-up model: " + error);
    ROS_INFO("live_mass_properties: on (joint_states, kiwi_controller/payload)");
  } else {
    ROS_INFO("live_mass_properties: off (the start-up model throughout)");
  }
  ros::AsyncSpinner spinner(1);
  spinner.start();
  controller.start();
  ros::waitForShutdown();
  controller.stop();
  return 0;
}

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
//  - ROS spinner: the cmd_vel callback validates and writes the lock-free CommandSlot; the
//    imu/data callback checks each sample (node/imu_input.hpp), turns it into base_link's
//    axes with the mount from tf and hands it to the loop (DriveCycle::pushImuSample); the
//    dynamic_reconfigure callback validates a friction set and hands it to the loop
//    (DriveCycle::setFrictionSettings, applied between two cycles); with
//    live_mass_properties the joint_states and payload callbacks (and a timer re-reading
//    the payloads' tf frames) compute the robot's mass properties, build the model and hand
//    it to the loop through the ModelHandoff (node/live_model.hpp): the loop switches
//    between two cycles, without a lock or an allocation.
#include "kiwi_controller/can/fd_framing_transport.h"
#include "kiwi_controller/loop/control_loop.hpp"
#include "kiwi_controller/loop/realtime.hpp"
#include "kiwi_controller/loop/timing_report.hpp"
#include "kiwi_controller/node/controller_params.hpp"
#include "kiwi_controller/node/diagnostics.hpp"
#include "kiwi_controller/node/drive_cycle.hpp"
#include "kiwi_controller/node/imu_input.hpp"
#include "kiwi_controller/node/live_model.hpp"
#include "kiwi_controller/urdf_model/urdf_tree.hpp"
#include "kiwi_controller/node/messages.hpp"
#include "kiwi_controller/phase_space/friction_markers.hpp"
#include "kiwi_controller/phase_space/phase_space_markers.hpp"
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <dynamic_reconfigure/server.h>
#include <kiwi_controller/FrictionConfig.h>
#include <geometry_msgs/InertiaStamped.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/JointState.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

using namespace kiwi_controller;

namespace {

// How long after start-up an IMU that never sent anything is reported as absent (once).
constexpr double kImuAbsentAfter_s = 3.0;
// The friction diagnostics name the latest refusal while messages came this recently.
constexpr double kImuRefusalRecent_s = 0.5;

std::string describe(const estimation::FrictionSettings& f) {
  return "friction_coefficient " + formatNumber(f.friction_coefficient) + ", friction_safety " +
         formatNumber(f.friction_safety) + ", friction_recovery_rate_per_s " + formatNumber(f.friction_recovery_rate_per_s) +
         ", friction_estimation " + (f.friction_estimation ? "true" : "false");
}

/// FrictionSettings ↔ the generated FrictionConfig (cfg/Friction.cfg): the same field names.
template <class To, class From>
To copyFrictionFields(const From& from) {
  To to;
  to.friction_coefficient = from.friction_coefficient;
  to.friction_safety = from.friction_safety;
  to.friction_recovery_rate_per_s = from.friction_recovery_rate_per_s;
  to.friction_estimation = from.friction_estimation;
  return to;
}

bool sameSettings(const estimation::FrictionSettings& a, const estimation::FrictionSettings& b) {
  return a.friction_coefficient == b.friction_coefficient && a.friction_safety == b.friction_safety &&
         a.friction_recovery_rate_per_s == b.friction_recovery_rate_per_s && a.friction_estimation == b.friction_estimation;
}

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
                 std::vector<master::DriveIdentity> identities, const estimation::EstimatorConfig& estimator,
                 const estimation::FrictionSettings& friction)
      : params_(params),
        model_(model),
        transport_(std::move(transport)),
        drive_(model_, master_config, params.drive, *transport_, estimator, friction),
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
    if (params_.phase_space_rate_hz > 0) {
      phase_space_pub_ = nh.advertise<visualization_msgs::MarkerArray>("kiwi_controller/phase_space", 1);
      friction_markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("kiwi_controller/friction_markers", 1);
    }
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
    updater_.add("friction", [this](diagnostic_updater::DiagnosticStatusWrapper& st) {
      node::FrictionDiagnostics d;
      d.use_imu = imu_config_.use_imu;
      d.estimator = diag_.estimator;
      {
        std::lock_guard<std::mutex> lock(friction_mutex_);
        d.settings = friction_;
      }
      {
        std::lock_guard<std::mutex> lock(imu_mutex_);
        d.imu = imu_stats_;
      }
      // A refusal says why only while messages still come; after that the topic is stale.
      if (loop::monotonicNow_s() - d.imu.last_message_s > kImuRefusalRecent_s) d.imu.last_was_refused = false;
      node::diagnoseFriction(d, st);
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
    ensureTf();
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

  /// imu/data → the slip detector (config.use_imu), or said once that it is ignored; before start().
  void enableImu(ros::NodeHandle& nh, const node::ImuInputConfig& config) {
    imu_config_ = config;
    imu_validator_ = node::ImuValidator(config);
    if (!config.use_imu) {
      ROS_INFO("use_imu false: imu/data ignored; encoder-only limits, slip cannot be detected");
      return;
    }
    ensureTf();
    imu_sub_ = nh.subscribe("imu/data", 50, &ControllerNode::onImu, this, ros::TransportHints().tcpNoDelay());
    ROS_INFO("imu/data: gyro full scale %g rad/s, accelerometer %g m/s^2 (imu_gyro_range_radps, imu_accel_range_mps2)",
             config.gyro_range_radps, config.accel_range_mps2);
  }

  /// The dynamic_reconfigure server of cfg/Friction.cfg on `pnh`, holding `in_use` (the
  /// YAML's, which the loop starts with); before start().
  void startReconfigure(const ros::NodeHandle& pnh, const estimation::FrictionSettings& in_use) {
    {
      std::lock_guard<std::mutex> lock(friction_mutex_);
      friction_ = in_use;
    }
    reconfigure_ = std::make_unique<dynamic_reconfigure::Server<kiwi_controller::FrictionConfig>>(reconfigure_mutex_, pnh);
    // The values in use, not the .cfg's defaults nor stale ~ parameters: `dynparam get` shows them.
    reconfigure_->updateConfig(copyFrictionFields<kiwi_controller::FrictionConfig>(in_use));
    reconfigure_->setCallback([this](kiwi_controller::FrictionConfig& config, std::uint32_t) { onReconfigure(config); });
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

  void ensureTf() {
    if (tf_buffer_) return;
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_);
  }

  // base_link ← `frame`, looked up once (an IMU is bolted on: its mount is static).
  bool imuMount(const std::string& frame, node::ImuMount& mount, std::string& why) {
    auto it = imu_mounts_.find(frame);
    if (it != imu_mounts_.end()) {
      mount = it->second;
      return true;
    }
    if (frame.empty()) {
      why = "header.frame_id is empty";
      return false;
    }
    Eigen::Isometry3d pose;
    std::string tf_error;
    if (!resolver()(frame, pose, tf_error)) {
      why = "no transform " + params_.base_frame + " <- '" + frame + "' (" + tf_error + ")";
      return false;
    }
    mount.rotation = Eigen::Quaterniond(pose.linear());
    mount.position_m = pose.translation();
    const std::string bad = node::validateMount(mount);
    if (!bad.empty()) {
      why = "the transform " + params_.base_frame + " <- '" + frame + "': " + bad;
      return false;
    }
    imu_mounts_[frame] = mount;
    char where[160];
    std::snprintf(where, sizeof where, "'%s' at (%g, %g, %g) m", frame.c_str(), mount.position_m.x(),
                  mount.position_m.y(), mount.position_m.z());
    ROS_INFO("imu/data: sensor %s in %s", where, params_.base_frame.c_str());
    std::lock_guard<std::mutex> lock(imu_mutex_);
    imu_stats_.mount = where;
    return true;
  }

  void onImu(const sensor_msgs::Imu::ConstPtr& msg) {
    const double loop_now = loop::monotonicNow_s();
    const double ros_now = ros::Time::now().toSec();
    node::ImuMessage m;
    m.stamp_s = msg->header.stamp.toSec();
    m.angular_velocity_radps = Eigen::Vector3d(msg->angular_velocity.x, msg->angular_velocity.y, msg->angular_velocity.z);
    m.linear_acceleration_mps2 =
        Eigen::Vector3d(msg->linear_acceleration.x, msg->linear_acceleration.y, msg->linear_acceleration.z);
    m.angular_velocity_covariance0 = msg->angular_velocity_covariance[0];
    m.linear_acceleration_covariance0 = msg->linear_acceleration_covariance[0];
    node::ImuVerdict verdict = imu_validator_.check(m);
    node::ImuMount mount;
    if (verdict.ok() && !imuMount(msg->header.frame_id, mount, verdict.reason)) verdict.key = "mount " + msg->header.frame_id;
    if (!verdict.reason.empty()) {
      {
        std::lock_guard<std::mutex> lock(imu_mutex_);
        ++imu_stats_.received;
        imu_stats_.last_message_s = loop_now;
        ++imu_stats_.refused;
        imu_stats_.last_refusal = verdict.reason;
        imu_stats_.last_was_refused = true;
      }
      if (throttle_.allow("imu " + verdict.key, loop_now))
        ROS_WARN("imu/data: %s: sample ignored", verdict.reason.c_str());
      return;
    }
    // The loop's clock is steady; ROS time may be wall or simulated: the offset between them now.
    drive_.pushImuSample(node::toBaseLink(m, mount, loop_now - ros_now));  // a refusal there: the estimator counts it
    std::lock_guard<std::mutex> lock(imu_mutex_);
    ++imu_stats_.received;
    imu_stats_.last_message_s = loop_now;
    ++imu_stats_.accepted;
    imu_stats_.last_was_refused = false;
  }

  void onReconfigure(kiwi_controller::FrictionConfig& config) {
    const estimation::FrictionSettings wanted = copyFrictionFields<estimation::FrictionSettings>(config);
    estimation::FrictionSettings current;
    {
      std::lock_guard<std::mutex> lock(friction_mutex_);
      current = friction_;
    }
    if (sameSettings(wanted, current)) return;  // setCallback's first call, or nothing changed
    const std::string error = estimation::validateFrictionSettings(wanted);
    if (!error.empty()) {
      ROS_WARN("dynamic_reconfigure: %s: refused, the friction settings in use stay (%s)", error.c_str(),
               describe(current).c_str());
      config = copyFrictionFields<kiwi_controller::FrictionConfig>(current);  // the server answers, and publishes, the values in use
      return;
    }
    drive_.setFrictionSettings(wanted);  // validated above: it takes them
    {
      std::lock_guard<std::mutex> lock(friction_mutex_);
      friction_ = wanted;
    }
    ROS_INFO("dynamic_reconfigure: %s: in use from the next cycle", describe(wanted).c_str());
  }

  // One line per change of the IMU's state in the loop; "no IMU" once, a while after start-up.
  void logImuState(const node::NodeSnapshot& s) {
    if (!imu_config_.use_imu || !s.valid) return;
    const estimation::ImuState state = s.estimator.imu;
    if (state != imu_state_logged_) {
      if (state == estimation::ImuState::kOk)
        ROS_INFO("imu/data: samples in use: slip detection and the friction estimate on");
      else if (state == estimation::ImuState::kStale)
        ROS_WARN("imu/data: stale (no usable sample within imu_timeout_s): encoder-only limits until samples are back");
      imu_state_logged_ = state;
    }
    if (state != estimation::ImuState::kNone) imu_absent_logged_ = true;
    if (imu_absent_logged_) return;
    if (imu_start_s_ < 0) imu_start_s_ = loop::monotonicNow_s();
    if (loop::monotonicNow_s() - imu_start_s_ < kImuAbsentAfter_s) return;
    std::uint64_t received;
    {
      std::lock_guard<std::mutex> lock(imu_mutex_);
      received = imu_stats_.received;
    }
    if (received == 0) ROS_WARN("no IMU on imu/data: encoder-only limits; slip cannot be detected");
    imu_absent_logged_ = true;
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
      logImuState(s);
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
    // The friction in use above the robot and the slip events on the path (odom), kept
    // whether or not anyone subscribes: the detector's count catches a slip between two looks.
    SlipEventTrail slip_events(kSlipEventCapacity);
    FrictionMarkerOptions friction_options;
    friction_options.text_frame_id = params_.base_frame;
    friction_options.path_frame_id = params_.odom_frame;
    visualization_msgs::MarkerArray friction_markers;
    while (running_ && ros::ok()) {
      schedule.waitNext();
      drive_.snapshots().read(s);
      if (!s.valid || s.cycles == last_cycles) continue;  // nothing new since the last build
      last_cycles = s.cycles;
      slip_events.update(s.estimator, s.odom.x_m, s.odom.y_m, s.result.time_s);
      if (friction_markers_pub_.getNumSubscribers() > 0) {
        buildFrictionMarkers(s.estimator, slip_events, friction_options, ros::Time(0, 0), friction_markers);
        friction_markers_pub_.publish(friction_markers);
      }
      if (phase_space_pub_.getNumSubscribers() == 0) continue;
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
  ros::Publisher odom_pub_, limits_pub_, wheels_pub_, joints_pub_, phase_space_pub_, friction_markers_pub_;
  static constexpr std::size_t kSlipEventCapacity = 512;  ///< slip events drawn on the path
  ros::Subscriber cmd_sub_, joint_states_sub_, payload_sub_, imu_sub_;
  ros::WallTimer payload_timer_;
  std::unique_ptr<node::LiveMassModel> live_;  // the callbacks' thread only
  node::ModelHandoff handoff_;
  RigidBody last_whole_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  LineThrottle throttle_;  // the spinner thread's warnings
  node::ImuInputConfig imu_config_;  // written before the threads start
  node::ImuValidator imu_validator_{node::ImuInputConfig()};  // the spinner thread only
  std::map<std::string, node::ImuMount> imu_mounts_;            // the spinner thread only
  std::mutex imu_mutex_;
  node::ImuInputStats imu_stats_;
  estimation::ImuState imu_state_logged_ = estimation::ImuState::kNone;  // the publisher thread only
  bool imu_absent_logged_ = false;
  double imu_start_s_ = -1.0;
  std::mutex friction_mutex_;
  estimation::FrictionSettings friction_;  // the settings in use (the YAML's, then the last valid set)
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<kiwi_controller::FrictionConfig>> reconfigure_;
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
    "  in:  cmd_vel (geometry_msgs/Twist); imu/data (sensor_msgs/Imu, unless ~use_imu false):\n"
    "       slip detection and the friction estimate; with ~live_mass_properties: joint_states,\n"
    "       kiwi_controller/payload (geometry_msgs/InertiaStamped)\n"
    "  out: odom, tf odom -> base_link, joint_states, kiwi_controller/limits,\n"
    "       kiwi_controller/wheel_states, kiwi_controller/phase_space (rviz), /diagnostics\n"
    "  Private parameters (~can_interface, ~control_rate_hz, ~robot, ...): docs/node.md\n"
    "  \"Parameters\". While it runs, the friction (dynamic_reconfigure, cfg/Friction.cfg):\n"
    "    rosrun dynamic_reconfigure dynparam set /kiwi_controller friction_coefficient 0.2\n"
    "  With the simulator: roslaunch kiwi_controller simulated_robot.launch\n";

// ~use_imu, ~imu_gyro_range_radps, ~imu_accel_range_mps2: the types here (one line each into
// `errors`), the ranges in node::validate; what was read into `log_lines`.
node::ImuInputConfig loadImuParams(const ros::NodeHandle& pnh, std::vector<std::string>& errors,
                                   std::vector<std::string>& log_lines) {
  node::ImuInputConfig c;
  XmlRpc::XmlRpcValue v;
  const std::string use = pnh.resolveName("use_imu");
  if (!pnh.getParam("use_imu", v)) log_lines.push_back(use + " = true (default)");
  else if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean) errors.push_back(use + ": expected true or false");
  else {
    c.use_imu = static_cast<bool>(v);
    log_lines.push_back(use + " = " + (c.use_imu ? "true" : "false"));
  }
  for (auto field : {std::make_pair("imu_gyro_range_radps", &c.gyro_range_radps),
                     std::make_pair("imu_accel_range_mps2", &c.accel_range_mps2)}) {
    const std::string name = pnh.resolveName(field.first);
    const char* unit = field.second == &c.gyro_range_radps ? " rad/s" : " m/s^2";
    if (!pnh.getParam(field.first, v)) {
      log_lines.push_back(name + " = " + formatNumber(*field.second) + unit + " (default)");
      continue;
    }
    if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) *field.second = static_cast<int>(v);
    else if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) *field.second = static_cast<double>(v);
    else {
      errors.push_back(name + ": expected a number");
      continue;
    }
    log_lines.push_back(name + " = " + formatNumber(*field.second) + unit);
  }
  return c;
}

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
  std::vector<std::string> imu_errors, imu_log;
  const node::ImuInputConfig imu = loadImuParams(pnh, imu_errors, imu_log);
  refuseIfAny(imu_errors);
  std::vector<std::string> imu_range_errors = node::validate(imu);
  for (std::string& line : imu_range_errors) line = ns + line;
  refuseIfAny(imu_range_errors);
  const RobotParamsResult robot = loadRobotParams(nh, pnh, node.params.wheel_joints, node.params.base_frame);
  if (!robot.ok()) refuse(robot.error);
  const RobotModelResult built = buildRobotModel(robot.params);
  if (!built.ok()) refuse(built.error);
  if (!built.model.has_dynamics) refuse(pnh.resolveName("robot") + ": the node needs exactly three wheels");
  const RobotModel model = built.model;
  const std::string friction_error = validateFriction(node.params, model.params);
  if (!friction_error.empty()) refuse(ns + friction_error);
  master::MasterConfig master_config = makeMasterConfig(node.params, model.params);
  const std::string master_error = validateMaster(master_config);
  if (!master_error.empty()) refuse(ns + master_error);
  const master::BusTrafficConfig traffic = makeBusTraffic(node.params, master_config);
  const std::string bus_load_error =
      master::checkBusLoad(traffic, node.params.can_bitrate_bps, node.params.can_bus_load_limit);
  if (!bus_load_error.empty()) refuse(ns + bus_load_error);

  for (const auto& line : node.log_lines) ROS_INFO("parameter %s", line.c_str());
  for (const auto& line : imu_log) ROS_INFO("parameter %s", line.c_str());
  for (const auto& line : robot.log_lines) ROS_INFO("robot %s", line.c_str());

  std::string transport_error;
  std::unique_ptr<can::Transport> transport =
      can::openTransport(node.params.can_interface, &transport_error, node.params.can_fd);
  if (!transport) refuse(pnh.resolveName("can_interface") + ": " + transport_error);
  if (node.params.can_fd) {  // the master's classical frames as CAN FD frames with BRS
    transport = can::FdFramingTransport::wrap(std::move(transport), &transport_error);
    if (!transport) refuse(pnh.resolveName("can_fd") + ": " + transport_error);
  }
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

  // The friction the loop starts with: the robot's μ and safety, the node's estimator settings.
  const estimation::FrictionSettings friction = makeFrictionSettings(node.params, model.params);
  estimation::EstimatorConfig estimator = makeEstimatorConfig(node.params);
  // The node checks the full scales in the sensor's axes (where a part clips); the estimator
  // checks again in base_link's, where one axis can reach √3 × the range: it refuses none
  // the node accepted.
  estimator.max_angular_velocity_radps = std::sqrt(3.0) * imu.gyro_range_radps;
  estimator.max_specific_force_mps2 = std::sqrt(3.0) * imu.accel_range_mps2;
  const std::string estimator_error = estimation::validate(estimator);
  if (!estimator_error.empty()) refuse(ns + estimator_error);
  ControllerNode controller(nh, node.params, master_config, model, std::move(transport), identities, estimator,
                            friction);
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
  controller.enableImu(nh, imu);
  controller.startReconfigure(pnh, friction);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  controller.start();
  ros::waitForShutdown();
  controller.stop();
  return 0;
}

// kiwi_controller_node: cmd_vel → limiter → CAN wheel references; wheel feedback →
// odometry, limits, wheel states, diagnostics (docs/node.md).
//
// Threads:
//  - control loop (optionally SCHED_FIFO): absolute-deadline period, DriveController::cycle
//    (CAN master poll → limiter → RPDO1s + SYNC), then a try-lock copy of its results into
//    a preallocated snapshot. No allocation, no ROS call, no blocking lock.
//  - publisher: at publish_rate, copies the snapshot and publishes odom, tf, wheel_states,
//    joint_states, limits (at limits_publish_rate) and runs the diagnostic updater.
//  - phase space: at phase_space_rate, only while kiwi_controller/phase_space has a
//    subscriber, copies the snapshot and builds the rviz markers (meshes: milliseconds and
//    allocations, so neither in the loop nor in the odometry publisher).
//  - ROS spinner: the cmd_vel callback validates and writes a lock-free CommandSlot.
#include "kiwi_controller/HalfSpace.h"
#include "kiwi_controller/Limits.h"
#include "kiwi_controller/WheelStates.h"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/master/drive_controller.hpp"
#include "kiwi_controller/loop/loop_timing.hpp"
#include "kiwi_controller/node/controller_params.hpp"
#include "kiwi_controller/loop/realtime.hpp"
#include "kiwi_controller/phase_space/phase_space_markers.hpp"
#include "kiwi_controller/common/cli_help.hpp"

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <tf2_ros/transform_broadcaster.h>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <thread>

using namespace kiwi_controller;

namespace {

// What the control loop hands to the publisher thread; fixed size, copied by value.
struct Snapshot {
  master::CycleResult result;
  master::Odometry odom;
  std::array<master::WheelFeedback, master::kMaxDrives> wheels;
  HalfSpaceSet acceleration_space;
  master::RxCounters rx;
  master::TxCounters tx;
  std::uint32_t transport_fault = 0;  // CanMaster::transportFault()
  std::uint64_t cycles = 0;
  bool valid = false;
};

struct LoopStats {
  master::MicrosecondHistogram lateness;     // cycle start − deadline
  master::MicrosecondHistogram work;         // the cycle's own duration
  master::MicrosecondHistogram cmd_latency;  // cmd_vel receipt → its frames written
  master::MicrosecondHistogram poll, compute, send;  // the work's parts (CycleResult)
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> late_250us{0};  // cycles starting > 250 µs after their deadline
};

class ControllerNode {
 public:
  ControllerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, const NodeParams& params, const RobotModel& model,
                 std::unique_ptr<can::Transport> transport)
      : nh_(nh),
        params_(params),
        model_(model),
        transport_(std::move(transport)),
        master_(makeMasterConfig(params, model.params), *transport_),
        controller_(model_, params.drive, master_) {
    odom_pub_ = nh_.advertise<nav_msgs::Odometry>("odom", 10);
    limits_pub_ = nh_.advertise<kiwi_controller::Limits>("kiwi_controller/limits", 10);
    wheels_pub_ = nh_.advertise<kiwi_controller::WheelStates>("kiwi_controller/wheel_states", 10);
    joints_pub_ = nh_.advertise<sensor_msgs::JointState>("joint_states", 10);
    if (params_.phase_space_rate_hz > 0)
      phase_space_pub_ = nh_.advertise<visualization_msgs::MarkerArray>("kiwi_controller/phase_space", 1);
    cmd_sub_ = nh_.subscribe("cmd_vel", 1, &ControllerNode::onCommand, this, ros::TransportHints().tcpNoDelay());
    (void)pnh;
    updater_.setHardwareID(transport_->describe());
    updater_.add("control loop", this, &ControllerNode::diagnoseLoop);
    updater_.add("CAN bus", this, &ControllerNode::diagnoseBus);
    updater_.add("command", this, &ControllerNode::diagnoseCommand);
    for (int i = 0; i < model_.wheel_count; ++i)
      updater_.add("wheel " + std::to_string(i + 1) + " amplifier (node " + std::to_string(params_.node_ids[i]) + ")",
                   [this, i](diagnostic_updater::DiagnosticStatusWrapper& s) { diagnoseWheel(s, i); });
    prepareMessages();
  }

  void start() {
    // Before the loop thread exists, so its stack and everything it touches is locked as it
    // is faulted in (MCL_FUTURE); a refusal (RLIMIT_MEMLOCK) is logged, the node runs on.
    if (params_.lock_memory) {
      const std::string why = realtime::lockMemory();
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
    const double now = master::monotonicNow_s();
    const Twist twist(msg->linear.x, msg->linear.y, msg->angular.z);
    if (const char* why = controller_.rejectCommand(twist)) {
      ++rejected_commands_;
      ROS_WARN_THROTTLE(1.0, "cmd_vel (%g, %g, %g) rejected: %s (bound: %g m/s, %g rad/s); holding the last good command",
                        twist.x(), twist.y(), twist.z(), why,
                        params_.drive.absurd_command_factor * controller_.maxLinearSpeed_mps(),
                        params_.drive.absurd_command_factor * controller_.maxAngularSpeed_radps());
      return;
    }
    slot_.write(twist, now);
  }

  void controlLoop() {
    if (params_.realtime_priority > 0) {
      sched_param sp{};
      sp.sched_priority = params_.realtime_priority;
      const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
      realtime_ok_ = rc == 0;
      if (rc != 0) ROS_WARN("realtime_priority %d: SCHED_FIFO refused (%s); running with normal scheduling",
                            params_.realtime_priority, std::strerror(rc));
    }
    if (params_.loop_cpu >= 0) {
      const std::string why = realtime::pinToCpu(params_.loop_cpu);
      pinned_ok_ = why.empty();
      if (!why.empty()) ROS_WARN("loop_cpu %d: pinning refused (%s); the loop runs on any CPU", params_.loop_cpu, why.c_str());
    }
    // With mlockall these pages then stay present: the loop's deepest calls do not fault.
    realtime::prefaultStack();
    master::PeriodicSchedule schedule(controller_.period_s(), params_.busy_wait_s);
    std::uint64_t last_sequence = 0;
    while (running_) {
      const double deadline = schedule.waitNext();
      const double start = master::monotonicNow_s();
      const master::CommandSlot::Command cmd = slot_.read();
      controller_.cycle(start, cmd);
      const double end = master::monotonicNow_s();
      stats_.lateness.add(start - deadline);
      overruns_.store(schedule.overruns(), std::memory_order_relaxed);
      stats_.work.add(end - start);
      stats_.poll.add(controller_.result().poll_s);
      stats_.compute.add(controller_.result().compute_s);
      stats_.send.add(controller_.result().send_s);
      if (start - deadline > 250e-6) stats_.late_250us.fetch_add(1, std::memory_order_relaxed);
      // A new command's frames are written now: cmd_vel receipt → CAN.
      if (cmd.sequence != last_sequence && cmd.sequence != 0) {
        stats_.cmd_latency.add(end - cmd.receipt_time_s);
        last_sequence = cmd.sequence;
      }
      const std::uint64_t cycles = stats_.cycles.fetch_add(1, std::memory_order_relaxed) + 1;
      std::unique_lock<std::mutex> lock(snapshot_mutex_, std::try_to_lock);
      if (lock.owns_lock()) {  // else the publisher is copying: skip, the next cycle writes
        snapshot_.result = controller_.result();
        snapshot_.odom = controller_.odometry();
        for (int i = 0; i < master_.wheelCount(); ++i) snapshot_.wheels[i] = master_.wheel(i);
        snapshot_.acceleration_space = controller_.workspace().acceleration_space;
        snapshot_.rx = master_.rxCounters();
        snapshot_.tx = master_.txCounters();
        snapshot_.transport_fault = master_.transportFault();
        snapshot_.cycles = cycles;
        snapshot_.valid = true;
      }
    }
    // Leaving: park the drives (Switched on, power stage off) for a few cycles.
    const double refs[master::kMaxDrives] = {};
    for (int k = 0; k < 3; ++k) {
      master_.poll(master::monotonicNow_s());
      master_.sendCycle(master::monotonicNow_s(), refs, false);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  void prepareMessages() {
    const int n = model_.wheel_count;
    wheels_msg_.reference_velocity_mps.resize(n);
    wheels_msg_.measured_velocity_mps.resize(n);
    wheels_msg_.position_rad.resize(n);
    wheels_msg_.current_A.resize(n);
    wheels_msg_.bus_voltage_V.resize(n);
    wheels_msg_.statusword.resize(n);
    wheels_msg_.fault_bits.resize(n);
    wheels_msg_.nmt_state.resize(n);
    joints_msg_.name.assign(params_.wheel_joints.begin(), params_.wheel_joints.begin() + n);
    joints_msg_.position.resize(n);
    joints_msg_.velocity.resize(n);
    odom_msg_.header.frame_id = params_.odom_frame;
    odom_msg_.child_frame_id = params_.base_frame;
    for (int i = 0; i < 6; ++i) {
      odom_msg_.pose.covariance[i * 7] = params_.pose_covariance_diagonal[i];
      odom_msg_.twist.covariance[i * 7] = params_.twist_covariance_diagonal[i];
    }
    tf_msg_.header.frame_id = params_.odom_frame;
    tf_msg_.child_frame_id = params_.base_frame;
    const HalfSpaceSet& v = controller_.workspace().velocity_space;
    limits_msg_.velocity_space.resize(v.size);
    for (int k = 0; k < v.size; ++k) fillHalfSpace(limits_msg_.velocity_space[k], v, k);
  }

  static void fillTag(kiwi_controller::HalfSpace& h, const ConstraintTag& tag) {
    h.kind = tag.kind == ConstraintKind::kNone ? static_cast<std::uint8_t>(kiwi_controller::HalfSpace::NONE)
                                               : static_cast<std::uint8_t>(tag.kind);
    h.wheel = tag.wheel < 0 ? 0 : static_cast<std::uint8_t>(tag.wheel + 1);
  }
  static void fillHalfSpace(kiwi_controller::HalfSpace& h, const HalfSpaceSet& set, int k) {
    for (int j = 0; j < 3; ++j) h.normal[j] = set.normal[k][j];
    h.offset = set.offset[k];
    fillTag(h, set.tag[k]);
  }
  static void fillVector(geometry_msgs::Vector3& out, const Twist& t) {
    out.x = t.x();
    out.y = t.y();
    out.z = t.z();
  }

  void publisherLoop() {
    master::PeriodicSchedule schedule(1.0 / params_.publish_rate_hz);
    const double limits_period = params_.limits_publish_rate_hz > 0 ? 1.0 / params_.limits_publish_rate_hz : 0.0;
    double last_limits_s = -1e9;
    Snapshot s;
    while (running_ && ros::ok()) {
      schedule.waitNext();
      {
        std::lock_guard<std::mutex> lock(snapshot_mutex_);
        s = snapshot_;
      }
      {
        std::lock_guard<std::mutex> lock(diag_mutex_);
        diag_ = s;
      }
      updater_.update();
      if (!s.valid) continue;
      // The cycle's steady-clock time as ROS time.
      const ros::Time stamp = ros::Time::now() - ros::Duration(master::monotonicNow_s() - s.result.time_s);
      publishOdometry(s, stamp);
      publishWheels(s, stamp);
      publishJoints(s, stamp);
      if (limits_pub_.getNumSubscribers() > 0 && s.result.time_s - last_limits_s >= limits_period - 1e-6) {
        publishLimits(s, stamp);
        last_limits_s = s.result.time_s;
      }
    }
  }

  void publishOdometry(const Snapshot& s, const ros::Time& stamp) {
    const double half = 0.5 * s.odom.yaw_rad;
    odom_msg_.header.stamp = stamp;
    odom_msg_.pose.pose.position.x = s.odom.x_m;
    odom_msg_.pose.pose.position.y = s.odom.y_m;
    odom_msg_.pose.pose.position.z = 0.0;
    odom_msg_.pose.pose.orientation.x = 0.0;
    odom_msg_.pose.pose.orientation.y = 0.0;
    odom_msg_.pose.pose.orientation.z = std::sin(half);
    odom_msg_.pose.pose.orientation.w = std::cos(half);
    odom_msg_.twist.twist.linear.x = s.odom.twist.x();
    odom_msg_.twist.twist.linear.y = s.odom.twist.y();
    odom_msg_.twist.twist.angular.z = s.odom.twist.z();
    odom_pub_.publish(odom_msg_);
    if (params_.publish_tf) {
      tf_msg_.header.stamp = stamp;
      tf_msg_.transform.translation.x = s.odom.x_m;
      tf_msg_.transform.translation.y = s.odom.y_m;
      tf_msg_.transform.rotation = odom_msg_.pose.pose.orientation;
      tf_.sendTransform(tf_msg_);
    }
  }

  void publishWheels(const Snapshot& s, const ros::Time& stamp) {
    wheels_msg_.header.stamp = stamp;
    for (int i = 0; i < model_.wheel_count; ++i) {
      const master::WheelFeedback& w = s.wheels[i];
      wheels_msg_.reference_velocity_mps[i] = w.reference_rim_speed_mps;
      wheels_msg_.measured_velocity_mps[i] = w.rim_speed_mps;
      wheels_msg_.position_rad[i] = w.position_rad;
      wheels_msg_.current_A[i] = w.current_A;
      wheels_msg_.bus_voltage_V[i] = w.bus_voltage_V;
      wheels_msg_.statusword[i] = w.statusword;
      wheels_msg_.fault_bits[i] = w.fault_bits;
      wheels_msg_.nmt_state[i] = w.nmt_state;
    }
    wheels_pub_.publish(wheels_msg_);
  }

  // For robot_state_publisher: the wheel joints' angles (encoders) and speeds.
  void publishJoints(const Snapshot& s, const ros::Time& stamp) {
    joints_msg_.header.stamp = stamp;
    for (int i = 0; i < model_.wheel_count; ++i) {
      joints_msg_.position[i] = s.wheels[i].position_rad;
      joints_msg_.velocity[i] = s.wheels[i].rim_speed_mps / model_.params.wheels[i].radius_m;
    }
    joints_pub_.publish(joints_msg_);
  }

  // The phase-space markers at the latest cycle's state. Builds only while someone
  // subscribes; a blocking lock is fine here (the loop only try-locks).
  void phaseSpaceLoop() {
    master::PeriodicSchedule schedule(1.0 / params_.phase_space_rate_hz);
    PhaseSpaceMarkerBuilder builder(model_);
    visualization_msgs::MarkerArray markers;
    Snapshot s;
    std::uint64_t last_cycles = 0;
    while (running_ && ros::ok()) {
      schedule.waitNext();
      if (phase_space_pub_.getNumSubscribers() == 0) continue;
      {
        std::lock_guard<std::mutex> lock(snapshot_mutex_);
        s = snapshot_;
      }
      if (!s.valid || s.cycles == last_cycles) continue;  // nothing new since the last build
      last_cycles = s.cycles;
      const LimiterOutput& out = s.result.limiter;
      // The wheels' forces for the rate the limiter commanded, at the twist it started from.
      Eigen::Vector3d drive_N, load_N;
      wheelForces(model_, cogAcceleration(model_, s.result.measured_twist, out.limited_accel), drive_N, load_N);
      // Stamp 0: rviz draws the markers at the latest odom → base_link it has. With the
      // cycle's own stamp they arrive before the tf of that cycle (tf goes out at
      // publish_rate) and rviz reports the transform as an error until it catches up.
      const ros::Time stamp(0, 0);
      builder.build(s.result.measured_twist, s.result.requested_twist, out, drive_N, load_N, stamp, markers);
      phase_space_pub_.publish(markers);
      phase_space_published_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void publishLimits(const Snapshot& s, const ros::Time& stamp) {
    kiwi_controller::Limits& m = limits_msg_;
    const LimiterOutput& out = s.result.limiter;
    m.header.stamp = stamp;
    m.header.frame_id = params_.base_frame;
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
    m.max_speed_in_commanded_direction =
        std::min(r.lambda, r.lambda_turn) * std::hypot(s.result.requested_twist.x(), s.result.requested_twist.y());
    m.zero_accel_feasible = r.zero_accel_feasible;
    m.projected = out.projected;
    limits_pub_.publish(m);
  }

  Snapshot diagSnapshot() {
    std::lock_guard<std::mutex> lock(diag_mutex_);
    return diag_;
  }

  void diagnoseLoop(diagnostic_updater::DiagnosticStatusWrapper& st) {
    const std::uint64_t cycles = stats_.cycles.load();
    const double now = master::monotonicNow_s();
    const double rate = last_diag_time_ > 0 ? (cycles - last_diag_cycles_) / (now - last_diag_time_) : 0.0;
    last_diag_cycles_ = cycles;
    last_diag_time_ = now;
    const std::uint64_t late = stats_.late_250us.load();
    const double late_fraction = lateFraction();
    if (late_fraction > 0.001) st.summary(diagnostic_msgs::DiagnosticStatus::WARN, "cycles start late");
    else st.summary(diagnostic_msgs::DiagnosticStatus::OK, "running");
    st.add("target rate [Hz]", params_.drive.control_rate_hz);
    st.add("measured rate [Hz]", rate);
    st.add("cycles", cycles);
    st.add("overruns (deadlines skipped)", overruns_.load());
    st.add("cycles starting > 250 us late", late);
    st.add("lateness p50/p99/max [us]", std::to_string(stats_.lateness.percentile_us(0.5)) + " / " +
                                            std::to_string(stats_.lateness.percentile_us(0.99)) + " / " +
                                            std::to_string(stats_.lateness.max_us()));
    st.add("work p50/p99/max [us]", std::to_string(stats_.work.percentile_us(0.5)) + " / " +
                                        std::to_string(stats_.work.percentile_us(0.99)) + " / " +
                                        std::to_string(stats_.work.max_us()));
    st.add("cmd_vel to CAN p50/p99 [us]", std::to_string(stats_.cmd_latency.percentile_us(0.5)) + " / " +
                                              std::to_string(stats_.cmd_latency.percentile_us(0.99)));
    st.add("SCHED_FIFO", realtime_ok_ ? "yes" : "no");
    st.add("memory locked (mlockall)", memory_locked_ ? "yes" : "no");
    st.add("pinned to CPU", pinned_ok_ ? std::to_string(params_.loop_cpu) : std::string("no"));
    st.add("busy wait [us]", params_.busy_wait_s * 1e6);
    st.add("phase-space messages published", phase_space_published_.load());
  }

  void diagnoseBus(diagnostic_updater::DiagnosticStatusWrapper& st) {
    const Snapshot s = diagSnapshot();
    const can::TransportStats t = transport_->stats();
    if (!s.valid) {
      st.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no cycle yet");
      return;
    }
    std::string why;
    if (s.result.bus_state == master::BusState::kFault) {
      master::CanMaster::describeFault(s.wheels.data(), master_.wheelCount(), s.transport_fault, why);
      st.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "fault: " + why);
    } else if (s.result.bus_state == master::BusState::kStarting) {
      st.summary(diagnostic_msgs::DiagnosticStatus::WARN, "starting: drives not all Operation enabled");
    } else {
      st.summary(diagnostic_msgs::DiagnosticStatus::OK, "operational");
    }
    st.add("interface", transport_->describe());
    st.add("bus state", master::toString(s.result.bus_state));
    st.add("frames received", s.rx.frames);
    st.add("frames ignored (bad flags/unknown id/bad dlc/bad value)",
           std::to_string(s.rx.bad_flags) + "/" + std::to_string(s.rx.unknown_id) + "/" +
               std::to_string(s.rx.bad_dlc) + "/" + std::to_string(s.rx.bad_value));
    st.add("SYNC sent", s.tx.sync);
    st.add("RPDO1 sent", s.tx.rpdo1);
    st.add("NMT sent", s.tx.nmt);
    st.add("send errors", s.tx.send_errors);
    st.add("transport bus-off", t.bus_off ? "yes" : "no");
  }

  void diagnoseCommand(diagnostic_updater::DiagnosticStatusWrapper& st) {
    const Snapshot s = diagSnapshot();
    const master::DriveMode mode = s.valid ? s.result.mode : master::DriveMode::kStarting;
    const int level = mode == master::DriveMode::kFaultStop ? diagnostic_msgs::DiagnosticStatus::ERROR
                      : mode == master::DriveMode::kDriving || mode == master::DriveMode::kWaitingForCommand ||
                              mode == master::DriveMode::kTimeoutStop
                          ? diagnostic_msgs::DiagnosticStatus::OK
                          : diagnostic_msgs::DiagnosticStatus::WARN;
    st.summary(level, master::toString(mode));
    st.add("mode", master::toString(mode));
    st.add("commands rejected (NaN/Inf/absurd)", rejected_commands_.load());
    st.add("command age [s]", s.result.command_age_s);
    st.add("lambda", s.result.limiter.reserves.lambda);
    st.add("sigma", s.result.limiter.reserves.sigma);
    st.add("odometry x, y [m], yaw [rad]", std::to_string(s.odom.x_m) + ", " + std::to_string(s.odom.y_m) + ", " +
                                               std::to_string(s.odom.yaw_rad));
  }

  void diagnoseWheel(diagnostic_updater::DiagnosticStatusWrapper& st, int i) {
    const Snapshot s = diagSnapshot();
    const master::WheelFeedback& w = s.wheels[i];
    static const char* const kStates[] = {"Not ready to switch on", "Switch on disabled", "Ready to switch on",
                                          "Switched on", "Operation enabled", "Quick stop active",
                                          "Fault reaction active", "Fault"};
    const char* state = w.has_tpdo1 ? kStates[w.drive_state] : "no feedback";
    if (w.faults != master::kFaultNone) st.summary(diagnostic_msgs::DiagnosticStatus::ERROR, std::string("fault, ") + state);
    else if (w.has_tpdo1 && w.drive_state == KIWI_CO402_OPERATION_ENABLED) st.summary(diagnostic_msgs::DiagnosticStatus::OK, state);
    else st.summary(diagnostic_msgs::DiagnosticStatus::WARN, state);
    char hex[16];
    st.add("drive state", state);
    std::snprintf(hex, sizeof hex, "0x%04X", w.statusword);
    st.add("statusword", hex);
    std::snprintf(hex, sizeof hex, "0x%02X", w.fault_bits);
    st.add("fault bits", hex);
    std::snprintf(hex, sizeof hex, "0x%04X", w.last_emcy_code);
    st.add("last EMCY code", hex);
    st.add("EMCY count", w.emcy_count);
    std::snprintf(hex, sizeof hex, "0x%02X", w.nmt_state);
    st.add("NMT state (heartbeat)", hex);
    st.add("heartbeat lost", (w.faults & master::kFaultHeartbeatLost) ? "yes" : "no");
    st.add("fault resets sent", w.fault_resets_sent);
    st.add("reference [m/s]", w.reference_rim_speed_mps);
    st.add("measured [m/s]", w.rim_speed_mps);
    st.add("current [A]", w.current_A);
    st.add("bus voltage [V]", w.bus_voltage_V);
  }

  // Deadlines missed: cycles that started > 250 µs late plus deadlines skipped in a stall
  // (no cycle started for them at all), over every deadline that passed.
  double lateFraction() const {
    const std::uint64_t deadlines = stats_.cycles.load() + overruns_.load();
    return deadlines ? static_cast<double>(stats_.late_250us.load() + overruns_.load()) / deadlines : 0.0;
  }

  void reportTiming() {
    char line[512];
    std::snprintf(line, sizeof line,
                  "timing: rate %.0f Hz, cycles %llu, start lateness p50 %ld us p99 %ld us p99.9 %ld us max %ld us, "
                  "within 250 us %.4f %%, work p50 %ld us p99 %ld us max %ld us, cmd_vel->CAN n %llu p50 %ld us "
                  "p99 %ld us max %ld us",
                  params_.drive.control_rate_hz, static_cast<unsigned long long>(stats_.cycles.load()),
                  stats_.lateness.percentile_us(0.5), stats_.lateness.percentile_us(0.99),
                  stats_.lateness.percentile_us(0.999), stats_.lateness.max_us(),
                  100.0 * (1.0 - lateFraction()), stats_.work.percentile_us(0.5),
                  stats_.work.percentile_us(0.99), stats_.work.max_us(),
                  static_cast<unsigned long long>(stats_.cmd_latency.count()), stats_.cmd_latency.percentile_us(0.5),
                  stats_.cmd_latency.percentile_us(0.99), stats_.cmd_latency.max_us());
    std::fprintf(stderr, "%s\n", line);
    if (!params_.timing_report_path.empty()) {
      rusage usage{};
      getrusage(RUSAGE_SELF, &usage);
      if (FILE* f = std::fopen(params_.timing_report_path.c_str(), "w")) {
        std::fprintf(f,
                     "{\"control_rate_hz\": %g, \"cycles\": %llu, \"lateness_p50_us\": %ld, \"lateness_p99_us\": %ld, "
                     "\"lateness_p999_us\": %ld, \"lateness_max_us\": %ld, \"fraction_within_250us\": %.6f, "
                     "\"work_p50_us\": %ld, \"work_p99_us\": %ld, \"work_max_us\": %ld, \"cmd_latency_count\": %llu, "
                     "\"cmd_latency_p50_us\": %ld, \"cmd_latency_p99_us\": %ld, \"cmd_latency_max_us\": %ld, "
                     "\"max_rss_kB\": %ld, \"sched_fifo\": %s, \"memory_locked\": %s, \"loop_cpu\": %d, "
                     "\"busy_wait_us\": %g, \"deadlines_skipped\": %llu, \"poll_p50_us\": %ld, \"poll_p99_us\": %ld, "
                     "\"compute_p50_us\": %ld, \"compute_p99_us\": %ld, \"send_p50_us\": %ld, \"send_p99_us\": %ld}\n",
                     params_.drive.control_rate_hz, static_cast<unsigned long long>(stats_.cycles.load()),
                     stats_.lateness.percentile_us(0.5), stats_.lateness.percentile_us(0.99),
                     stats_.lateness.percentile_us(0.999), stats_.lateness.max_us(), 1.0 - lateFraction(),
                     stats_.work.percentile_us(0.5), stats_.work.percentile_us(0.99), stats_.work.max_us(),
                     static_cast<unsigned long long>(stats_.cmd_latency.count()), stats_.cmd_latency.percentile_us(0.5),
                     stats_.cmd_latency.percentile_us(0.99), stats_.cmd_latency.max_us(), usage.ru_maxrss,
                     realtime_ok_ ? "true" : "false", memory_locked_ ? "true" : "false",
                     pinned_ok_ ? params_.loop_cpu : -1, params_.busy_wait_s * 1e6,
                     static_cast<unsigned long long>(overruns_.load()), stats_.poll.percentile_us(0.5),
                     stats_.poll.percentile_us(0.99), stats_.compute.percentile_us(0.5),
                     stats_.compute.percentile_us(0.99), stats_.send.percentile_us(0.5), stats_.send.percentile_us(0.99));
        std::fclose(f);
      }
    }
  }

  ros::NodeHandle& nh_;
  NodeParams params_;
  const RobotModel& model_;
  std::unique_ptr<can::Transport> transport_;
  master::CanMaster master_;
  master::DriveController controller_;
  master::CommandSlot slot_;
  LoopStats stats_;
  std::atomic<bool> running_{true};
  std::atomic<std::uint64_t> rejected_commands_{0};
  std::atomic<std::uint64_t> overruns_{0};
  bool realtime_ok_ = false;
  bool memory_locked_ = false;
  std::atomic<bool> pinned_ok_{false};
  std::atomic<std::uint64_t> phase_space_published_{0};
  std::thread loop_thread_, publisher_thread_, phase_space_thread_;
  std::mutex snapshot_mutex_, diag_mutex_;
  Snapshot snapshot_, diag_;
  ros::Publisher odom_pub_, limits_pub_, wheels_pub_, joints_pub_, phase_space_pub_;
  ros::Subscriber cmd_sub_;
  tf2_ros::TransformBroadcaster tf_;
  diagnostic_updater::Updater updater_;
  nav_msgs::Odometry odom_msg_;
  geometry_msgs::TransformStamped tf_msg_;
  kiwi_controller::WheelStates wheels_msg_;
  sensor_msgs::JointState joints_msg_;
  kiwi_controller::Limits limits_msg_;
  std::uint64_t last_diag_cycles_ = 0;
  double last_diag_time_ = -1.0;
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
    "  in:  cmd_vel (geometry_msgs/Twist)\n"
    "  out: odom, tf odom -> base_link, joint_states, kiwi_controller/limits,\n"
    "       kiwi_controller/wheel_states, kiwi_controller/phase_space (rviz), /diagnostics\n"
    "  Private parameters (~can_interface, ~control_rate, ~robot, ...): docs/node.md\n"
    "  \"Parameters\". With the simulator: roslaunch kiwi_controller simulated_robot.launch\n";

}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;  // before ros::init: no master needed
  ros::init(argc, argv, "kiwi_controller");
  ros::NodeHandle nh, pnh("~");

  const NodeParamsResult node = loadNodeParams(pnh);
  if (!node.ok()) {
    for (std::size_t i = 0; i + 1 < node.errors.size(); ++i)
      std::fprintf(stderr, "kiwi_controller_node: %s\n", node.errors[i].c_str());
    refuse(node.errors.back());
  }
  const RobotParamsResult robot = loadRobotParams(nh, pnh, node.params.wheel_joints, node.params.base_frame);
  if (!robot.ok()) refuse(robot.error);
  const RobotModelResult built = buildRobotModel(robot.params);
  if (!built.ok()) refuse(built.error);
  if (!built.model.has_dynamics) refuse(pnh.resolveName("robot") + ": the node needs exactly three wheels");
  const RobotModel model = built.model;
  const std::string master_error = master::validate(makeMasterConfig(node.params, model.params));
  if (!master_error.empty()) refuse(pnh.getNamespace() + "/" + master_error);
  const std::string drive_error = master::validate(node.params.drive);
  if (!drive_error.empty()) refuse(pnh.getNamespace() + "/" + drive_error);

  for (const auto& line : node.log_lines) ROS_INFO("parameter %s", line.c_str());
  for (const auto& line : robot.log_lines) ROS_INFO("robot %s", line.c_str());

  std::string transport_error;
  std::unique_ptr<can::Transport> transport = can::openTransport(node.params.can_interface, &transport_error);
  if (!transport) refuse(pnh.resolveName("can_interface") + ": " + transport_error);
  ROS_INFO("CAN: %s, nodes %d/%d/%d, control %.0f Hz", transport->describe().c_str(), node.params.node_ids[0],
           node.params.node_ids[1], node.params.node_ids[2], node.params.drive.control_rate_hz);

  ControllerNode controller(nh, pnh, node.params, model, std::move(transport));
  ros::AsyncSpinner spinner(1);
  spinner.start();
  controller.start();
  ros::waitForShutdown();
  controller.stop();
  return 0;
}

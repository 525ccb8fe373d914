// kiwi_demo_summary: progress and a final summary of a planner demo run, for headless use.
// Listens to sim/ground_truth (time, distance), sim/wheel_slip (slip time: any wheel
// slipping), sim/collision (collision count, rising edges), kiwi_controller/wheel_states
// (peak measured rim speed) and the planner's status topic (~status_topic, default
// /kiwi_planner/status). Prints each new goal the status names, progress every
// ~report_period_s wall seconds, and the summary when the status says "done" (result
// "completed", exit 0, when it says "done: all goals reached"; else "incomplete", exit 1:
// goals were given up), when ~timeout_s seconds of ROS time (simulated time with
// use_sim_time) have passed since the first pose (result "timeout", exit 1; 0 = no limit),
// or at shutdown (result "interrupted", exit 1). The summary line is
//   SUMMARY: time T s, distance D m, slip time S s, collisions C, peak rim speed P m/s, result R, status "…"
// Run as a required node, its exit ends the launch. roslaunch reports a required node's end
// as "REQUIRED process … has died!" even with exit code 0, so scripts/demo.sh sets
// ~exit_after_summary false: the node stays after the summary until the launch is shut down
// (demo.sh stops roslaunch with SIGINT when it sees the SUMMARY line and reads the result).
// It also publishes the ground truth as a line for rviz: sim/ground_truth_path
// (nav_msgs/Path, latched, in sim/ground_truth's frame), a pose whenever the robot has moved
// ~path_min_spacing_m (default 0.02 m), at most ~path_max_poses (default 20000; beyond
// that the path is thinned to every second pose), sent at most ~path_rate_hz (default 2,
// wall time) and only when it changed.
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/phase_space/pose_trail.hpp"
#include "kiwi_controller/ros_common/renamed_params.hpp"

#include <kiwi_controller/WheelSlip.h>
#include <kiwi_controller/WheelStates.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace {
const char* const kUsage =
    "usage: kiwi_demo_summary [ROS remappings]\n"
    "  Progress and the final SUMMARY line (time, distance, slip time, collisions, peak rim\n"
    "  speed, result completed|incomplete|timeout|interrupted) of a planner demo run, for headless use.\n"
    "  in:  sim/ground_truth, sim/wheel_slip, sim/collision, kiwi_controller/wheel_states,\n"
    "       the planner's status (~status_topic, default /kiwi_planner/status)\n"
    "  out: lines on stdout; exit 0 when the goal sequence completed, else 1;\n"
    "       sim/ground_truth_path (nav_msgs/Path, latched): the ground truth as a line for rviz\n"
    "  Parameters: ~status_topic, ~report_period_s, ~timeout_s, ~exit_after_summary (default true;\n"
    "  false: stay until shutdown), ~path_min_spacing_m (0.02), ~path_max_poses (20000),\n"
    "  ~path_rate_hz (2): docs/planners.md \"Demo\". bash scripts/demo.sh runs it.\n";
}  // namespace

int main(int argc, char** argv) {
  if (kiwi_controller::cli::printHelpIfAsked(argc, argv, kUsage)) return 0;  // before ros::init
  ros::init(argc, argv, "kiwi_demo_summary");
  ros::NodeHandle nh, pnh("~");
  std::string status_topic;
  double report_period_s = 5.0;
  const std::string renamed =
      kiwi_controller::refuseRenamedParams(pnh, {{"report_period", "report_period_s"}, {"timeout", "timeout_s"}});
  if (!renamed.empty()) {
    ROS_FATAL("kiwi_demo_summary: %s", renamed.c_str());
    return 1;
  }
  pnh.param<std::string>("status_topic", status_topic, "/kiwi_planner/status");
  pnh.param("report_period_s", report_period_s, 5.0);
  double timeout_s = 0.0;
  pnh.param("timeout_s", timeout_s, 0.0);
  bool exit_after_summary = true;
  pnh.param("exit_after_summary", exit_after_summary, true);
  double path_min_spacing_m = 0.02, path_rate_hz = 2.0;
  int path_max_poses = 20000;
  pnh.param("path_min_spacing_m", path_min_spacing_m, path_min_spacing_m);
  pnh.param("path_max_poses", path_max_poses, path_max_poses);
  pnh.param("path_rate_hz", path_rate_hz, path_rate_hz);
  const std::string trail_error =
      kiwi_controller::PoseTrail::validate(path_min_spacing_m, static_cast<std::size_t>(std::max(path_max_poses, 0)));
  if (!trail_error.empty() || !(path_rate_hz > 0.0 && path_rate_hz <= 100.0)) {
    ROS_FATAL("kiwi_demo_summary: ~path_%s", trail_error.empty() ? "rate_hz: must be within 0..100 Hz" : trail_error.c_str());
    return 1;
  }
  kiwi_controller::PoseTrail trail(path_min_spacing_m, static_cast<std::size_t>(path_max_poses));
  ros::Publisher path_pub = nh.advertise<nav_msgs::Path>("sim/ground_truth_path", 1, true);
  nav_msgs::Path path_msg;
  std::size_t published_version = 0;

  double distance_m = 0.0, slip_time_s = 0.0, peak_rim_mps = 0.0;
  int collisions = 0;
  bool in_collision = false, have_pose = false, done = false;
  double last_x = 0, last_y = 0;
  ros::Time start, last_pose_stamp, last_slip_stamp;
  std::string status, goal_label;

  auto sub_pose = nh.subscribe<nav_msgs::Odometry>("sim/ground_truth", 20, [&](const nav_msgs::Odometry::ConstPtr& m) {
    const double x = m->pose.pose.position.x, y = m->pose.pose.position.y;
    if (have_pose) distance_m += std::hypot(x - last_x, y - last_y);
    else start = m->header.stamp;
    have_pose = true;
    last_x = x;
    last_y = y;
    last_pose_stamp = m->header.stamp;
    const auto& q = m->pose.pose.orientation;
    trail.add({x, y, std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)),
               m->header.stamp.toSec()});
    path_msg.header.frame_id = m->header.frame_id;
  });
  // The path, rebuilt from the trail when it changed (at most path_rate_hz: a long run's
  // path is a few MB).
  auto publishPath = [&] {
    if (trail.version() == published_version) return;
    published_version = trail.version();
    const auto& poses = trail.poses();
    path_msg.header.stamp = last_pose_stamp;
    path_msg.poses.resize(poses.size());
    for (std::size_t i = 0; i < poses.size(); ++i) {
      geometry_msgs::PoseStamped& p = path_msg.poses[i];
      p.header.frame_id = path_msg.header.frame_id;
      p.header.stamp.fromSec(poses[i].stamp_s);
      p.pose.position.x = poses[i].x_m;
      p.pose.position.y = poses[i].y_m;
      p.pose.orientation.z = std::sin(0.5 * poses[i].yaw_rad);
      p.pose.orientation.w = std::cos(0.5 * poses[i].yaw_rad);
    }
    path_pub.publish(path_msg);
  };
  ros::WallTime last_path = ros::WallTime::now();
  auto sub_slip = nh.subscribe<kiwi_controller::WheelSlip>("sim/wheel_slip", 50, [&](const kiwi_controller::WheelSlip::ConstPtr& m) {
    bool any = false;
    for (bool s : m->slipping) any = any || s;
    if (any && !last_slip_stamp.isZero()) slip_time_s += (m->header.stamp - last_slip_stamp).toSec();
    last_slip_stamp = m->header.stamp;
  });
  auto sub_col = nh.subscribe<std_msgs::Bool>("sim/collision", 20, [&](const std_msgs::Bool::ConstPtr& m) {
    if (m->data && !in_collision) ++collisions;
    in_collision = m->data;
  });
  auto sub_wheels = nh.subscribe<kiwi_controller::WheelStates>("kiwi_controller/wheel_states", 20,
      [&](const kiwi_controller::WheelStates::ConstPtr& m) {
        for (double v : m->measured_velocity_mps) peak_rim_mps = std::max(peak_rim_mps, std::abs(v));
      });
  auto sub_status = nh.subscribe<std_msgs::String>(status_topic, 5, [&](const std_msgs::String::ConstPtr& m) {
    // Only the "goal k/n" part: the detail changes every control period.
    const std::string label = m->data.substr(0, m->data.find(':'));
    if (label != goal_label) {
      std::printf("planner: %s\n", m->data.c_str());
      std::fflush(stdout);
      goal_label = label;
    }
    status = m->data;
    if (status.rfind("done", 0) == 0) done = true;
  });

  auto elapsed = [&] { return have_pose ? (last_pose_stamp - start).toSec() : 0.0; };
  auto summary = [&](const char* title, const char* result) {
    std::printf("%s: time %.1f s, distance %.2f m, slip time %.2f s, collisions %d, peak rim speed %.3f m/s, result %s, status \"%s\"\n",
                title, elapsed(), distance_m, slip_time_s, collisions, peak_rim_mps, result, status.c_str());
    std::fflush(stdout);
  };
  ros::WallTime last_report = ros::WallTime::now();
  ros::WallRate rate(20.0);  // wall: keeps spinning while /clock has not started
  bool timed_out = false;
  while (ros::ok() && !done && !timed_out) {
    ros::spinOnce();
    if ((ros::WallTime::now() - last_report).toSec() >= report_period_s) {
      summary("progress", "running");
      last_report = ros::WallTime::now();
    }
    if ((ros::WallTime::now() - last_path).toSec() >= 1.0 / path_rate_hz) {
      publishPath();
      last_path = ros::WallTime::now();
    }
    timed_out = timeout_s > 0.0 && elapsed() > timeout_s;
    rate.sleep();
  }
  const bool completed = done && status == "done: all goals reached";
  const char* result = completed ? "completed" : done ? "incomplete" : (timed_out ? "timeout" : "interrupted");
  publishPath();  // the whole run, for a view that stays open
  summary("SUMMARY", result);
  if (!exit_after_summary) ros::waitForShutdown();  // the launch ends on its owner's SIGINT
  return completed ? 0 : 1;
}

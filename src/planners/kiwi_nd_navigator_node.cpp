// kiwi_nd_navigator: MRPT 2.5 reactive navigation (CHolonomicND over CPTG_Holo_Blend) for
// the kiwi robot, holonomic commands on cmd_vel, the PTG's limits updated every step from
// kiwi_controller/limits (nd_navigator.hpp). Topics and common params: PlannerNodeIo.
// ND params under ~nd/, named as the fields of NdParams: robot_radius_m, safety_margin_m,
// min_safety_margin_m, passage_slack_m,
// ref_distance_m, num_paths, speed_cap_mps, angular_fraction, t_ramp_min_s, t_ramp_cap_s, direction_ramps,
// obstacle_max_age_s, nav_period_s (between MRPT navigation steps, default 0.2), and
// mrpt_time_log (default false: MRPT's time-logger reports off).
// The velocity space compiled into expr_V is the one in the first limits message.
#include "kiwi_controller/planners/navigation_session.hpp"
#include "kiwi_controller/planners/nd_navigator.hpp"
#include "planner_ros_common.hpp"

#include <ros/ros.h>

#include <memory>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

namespace {
const char* const kSummary = R"(  MRPT's reactive navigation (Nearness Diagram over a holonomic PTG) with the PTG's limits
  updated every step from kiwi_controller/limits, driving a goal sequence along global paths.
)";
const char* const kOwnParams = R"(  ~nd/* (robot_radius, safety_margin, nav_period, mrpt_time_log, ...): docs/planners.md "ND".
)";
}  // namespace

int main(int argc, char** argv) {
  const RenamedParams renamed{{"robot_radius", "robot_radius_m"}, {"safety_margin", "safety_margin_m"},
                              {"ref_distance", "ref_distance_m"}, {"speed_cap", "speed_cap_mps"},
                              {"t_ramp_min", "t_ramp_min_s"}, {"t_ramp_cap", "t_ramp_cap_s"},
                              {"obstacle_max_age", "obstacle_max_age_s"}, {"nav_period", "nav_period_s"}};
  PlannerNodeStart start = startPlannerNode(
      argc, argv, {"kiwi_nd_navigator", kSummary, kOwnParams, "nd", renamed, NdParams().robot_radius_m, NdParams().safety_margin_m});
  if (start.exit_code >= 0) return start.exit_code;
  PlannerNodeIo& io = *start.io;
  ros::NodeHandle& pnh = *start.pnh;
  std::string error;
  NdParams p;
  p.goal_tolerance_m = io.goalTolerance();
  p.control_period_s = io.controlPeriod();
  double nav_period_s = 0.2;
  ros::NodeHandle n(pnh, "nd");
  n.param("robot_radius_m", p.robot_radius_m, p.robot_radius_m);
  n.param("safety_margin_m", p.safety_margin_m, p.safety_margin_m);
  n.param("min_safety_margin_m", p.min_safety_margin_m, p.min_safety_margin_m);
  n.param("passage_slack_m", p.passage_slack_m, p.passage_slack_m);
  n.param("ref_distance_m", p.ref_distance_m, p.ref_distance_m);
  n.param("num_paths", p.num_paths, p.num_paths);
  n.param("speed_cap_mps", p.speed_cap_mps, p.speed_cap_mps);
  n.param("angular_fraction", p.angular_fraction, p.angular_fraction);
  n.param("t_ramp_min_s", p.t_ramp_min_s, p.t_ramp_min_s);
  n.param("t_ramp_cap_s", p.t_ramp_cap_s, p.t_ramp_cap_s);
  n.param("direction_ramps", p.direction_ramps, p.direction_ramps);
  n.param("obstacle_max_age_s", p.obstacle_max_age_s, p.obstacle_max_age_s);
  n.param("nav_period_s", nav_period_s, nav_period_s);
  n.param("mrpt_time_log", p.mrpt_time_log, p.mrpt_time_log);
  n.param("stop_clearance_m", p.stop_clearance_m, p.stop_clearance_m);
  n.param("contact_guard", p.contact_guard, p.contact_guard);
  n.param("guard_clearance_m", p.guard_clearance_m, p.guard_clearance_m);
  n.param("guard_braking_fraction", p.guard_braking_fraction, p.guard_braking_fraction);
  n.param("stuck_time_s", p.stuck_time_s, p.stuck_time_s);
  n.param("stuck_progress_m", p.stuck_progress_m, p.stuck_progress_m);
  n.param("recovery_distance_m", p.recovery_distance_m, p.recovery_distance_m);
  n.param("recovery_lookahead_m", p.recovery_lookahead_m, p.recovery_lookahead_m);
  n.param("recovery_speed_mps", p.recovery_speed_mps, p.recovery_speed_mps);
  n.param("max_recoveries", p.max_recoveries, p.max_recoveries);
  error = validate(p);
  if (error.empty() && !(nav_period_s > 0.0)) error = "nd/nav_period_s: must be > 0";
  if (!error.empty()) {
    ROS_FATAL("kiwi_nd_navigator: ~%s", error.c_str());
    return 1;
  }
  // The PTG's least shape must fit where the global path leads, or ND stops at narrow passages.
  double global_radius_m = globalPathRadius(p.robot_radius_m, p.safety_margin_m);
  pnh.param("global/robot_radius_m", global_radius_m, global_radius_m);
  if (p.robot_radius_m + p.min_safety_margin_m > global_radius_m + 1e-9)
    ROS_WARN("kiwi_nd_navigator: ~nd/robot_radius_m + ~nd/min_safety_margin_m = %.3f m exceeds ~global/robot_radius_m = "
             "%.3f m: ND will see passages the global path leads through as closed",
             p.robot_radius_m + p.min_safety_margin_m, global_radius_m);

  // The callbacks read the inputs of the current control period.
  double now_s = 0.0, scan_stamp_s = -1e9, last_nav_s = -1e9;
  Pose2 pose = Pose2::Zero();
  Twist twist = Twist::Zero();
  std::vector<Eigen::Vector2d> points;
  NdRobotCallbacks cb;
  cb.now_s = [&] { return now_s; };
  cb.pose_and_twist = [&](Pose2& p_out, Twist& q_out, double& t) { p_out = pose; q_out = twist; t = now_s; return true; };
  cb.obstacles = [&](std::vector<Eigen::Vector2d>& pts, double& t) { pts = points; t = scan_stamp_s; return scan_stamp_s > -1e8; };
  std::unique_ptr<NdNavigator> nav;

  io.run(
      [&](const PlannerNodeIo::Inputs& in, PlannerNodeIo::Outputs& out) {
        now_s = in.now.toSec();
        pose = in.pose;
        twist = in.twist;
        points = *in.obstacles_base;
        scan_stamp_s = in.obstacles_stamp_s;
        if (!nav) {
          nav = std::make_unique<NdNavigator>(p, in.limits->velocity_space, cb);
          ROS_INFO("kiwi_nd_navigator: MRPT navigator ready (W_MAX %.3f rad/s)", nav->wMax());
        }
        nav->setLimits(*in.limits);
        if (in.path && !in.path->empty()) {
          // The global path (odom) as MRPT waypoints; a replan replaces it without a stop.
          if (in.new_goal || in.path_changed) nav->navigateWaypoints(*in.path, in.target);
          if (in.new_goal) last_nav_s = -1e9;
        } else if (in.new_goal) {
          nav->navigate(in.target);
          last_nav_s = -1e9;
        }
        if (now_s - last_nav_s >= nav_period_s - 1e-9) {
          nav->step();
          last_nav_s = now_s;
        }
        out.goal_reached = nav->state() == NdNavigator::State::kReached;
        out.command = out.goal_reached ? Twist::Zero() : nav->command();
        out.detail = nav->status();
      },
      [&](const std::string&) {
        if (nav && nav->state() == NdNavigator::State::kNavigating) nav->cancel();
      });
  return 0;
}

// ROS glue shared by the planner nodes: kiwi_controller/Limits → PlannerLimits,
// LaserScan → points in base_link, odometry → pose and twist.
#pragma once

#include "kiwi_controller/planners/planner_limits.hpp"

#include <kiwi_controller/HalfSpace.h>
#include <kiwi_controller/Limits.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/LaserScan.h>

#include <string>
#include <vector>

namespace kiwi_controller {

/// Copies the message's velocity_space and acceleration_space (at measured_twist). Returns
/// an error line when a set is empty or holds more rows than HalfSpaceSet can.
std::string limitsFromMessage(const kiwi_controller::Limits& msg, planners::PlannerLimits& out);

/// Scan ranges → points in the scan's frame, which must be base_link or a frame at
/// `mount_xy`/`mount_yaw` in it (the world simulator's `laser`).
void scanToBasePoints(const sensor_msgs::LaserScan& scan, double mount_x, double mount_y, double mount_yaw,
                      std::vector<Eigen::Vector2d>& points);

/// The twist one period `period_s` from the limits' measured twist towards zero along −q_m
/// at the largest rate φ_a allows (zero when that is reachable): what the nodes send to stop.
Twist brakingCommand(const planners::PlannerLimits& limits, double period_s);

/// Pose (x, y, yaw) and body twist (the message's twist is in child_frame_id = base_link).
void poseTwistFromOdometry(const nav_msgs::Odometry& odom, planners::Pose2& pose, Twist& twist);

}  // namespace kiwi_controller

#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/planners/navigation_session.hpp"
#include "kiwi_controller/planners/pose_history.hpp"
#include "kiwi_controller/ros_common/renamed_params.hpp"

#include <actionlib/server/simple_action_server.h>
#include <geometry_msgs/PoseStamped.h>
#include <kiwi_controller/NavigateToAction.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>

#include <functional>
#include <memory>

namespace kiwi_controller {

/// nav_msgs/OccupancyGrid → the ROS-free grid (origin's yaw from its quaternion). Error line
/// when the sizes or the resolution are inconsistent.
std::string gridFromMessage(const nav_msgs::OccupancyGrid& msg, world::OccupancyGrid& out);

/// The LaserScan's beams as LaserParams (mount (x, y, yaw) of its frame in base_link).
world::LaserParams laserFromScan(const sensor_msgs::LaserScan& scan, double mount_x, double mount_y,
                                 double mount_yaw);

/// The --help lines both planner nodes share, after their own: PlannerNodeIo's topics and
/// parameters (each node adds its own parameters and where they are documented).
inline constexpr const char* kPlannerNodeIoHelp =
    "  in:  odom (nav_msgs/Odometry), scan (sensor_msgs/LaserScan), kiwi_controller/limits,\n"
    "       map (nav_msgs/OccupancyGrid, latched: the global planner's map), move_base_simple/goal\n"
    "       (replaces the goal sequence), navigate_to (action kiwi_controller/NavigateTo)\n"
    "  out: cmd_vel (geometry_msgs/Twist), ~status (String), ~goal (PoseStamped), ~path (local),\n"
    "       ~global_path (nav_msgs/Path in map), ~obstacle_memory (visualization_msgs/Marker)\n"
    "  Parameters: ~control_rate, ~goal_file or ~goals, ~goal_tolerance, ~goal_timeout_s, ~start,\n"
    "  ~scan_max_age, ~limits_max_age, ~laser_mount, ~use_map, ~global/*, ~route/*, ~memory/*\n"
    "  (docs/planners.md \"Common node interface\"), and\n";

/// Inputs, goals, navigation and outputs shared by kiwi_dwa_planner and kiwi_nd_navigator.
///  subscribes: odom (nav_msgs/Odometry: pose and the measured body twist), scan,
///              kiwi_controller/limits, map (latched grid: a global path to each goal),
///              move_base_simple/goal (replaces the sequence)
///  action:     navigate_to (kiwi_controller/NavigateTo): one goal with feedback and a
///              result; a new goal preempts, a cancel stops the robot (braking in φ_a)
///  publishes:  cmd_vel (geometry_msgs/Twist: linear.x, linear.y, angular.z) every control
///              period, ~status (std_msgs/String), ~goal (PoseStamped, latched), ~path,
///              ~global_path (latched), ~obstacle_memory (Marker, 2 Hz)
///  params:     ~control_rate_hz (10), ~scan_max_age_s (0.5), ~limits_max_age_s (0.5),
///              ~goals (list of [x, y, yaw_deg]) or ~goal_file (YAML), ~goal_tolerance_m (0.15),
///              ~goal_timeout_s (0 = none), ~laser_mount ([x, y, yaw_deg] of the scan frame in
///              base_link, default 0), ~start ([x, y, yaw_deg], the robot's start in `map`,
///              default the goal file's `start:`, else 0): odom's origin in map; ~use_map
///              (true), ~global/{robot_radius_m, inflation_radius_m, cost_weight,
///              unknown_is_lethal}, ~route/{lookahead_m, blocked_check_period_s,
///              give_up_after_s, carrot_in_sight, sight_radius_m}, ~memory/{enabled, persistence_s,
///              max_points}.
///              Goals (file, ~goals and a move_base_simple/goal stamped in `map`) are in map
///              and converted to odom.
/// Without fresh odometry, scan and limits it commands zero and says why on ~status.
class PlannerNodeIo {
 public:
  /// What the planner gets each period: PlannerStepInput (its time_s the ROS time), the
  /// obstacles (latest scan and, in the laser's blind sector, the memory and the map) in
  /// obstacles_base; `goal` is the carrot on the global path and `target` the goal itself.
  struct Inputs : planners::PlannerStepInput {
    ros::Time now;
  };
  /// What it answers: the command, reached, its status detail and local path (odom).
  using Outputs = planners::PlannerStepOutput;
  using Planner = std::function<void(const Inputs&, Outputs&)>;
  /// Called instead of the planner when inputs are missing or stale (to reset state).
  using Halt = std::function<void(const std::string& why)>;

  PlannerNodeIo(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& name);
  /// Error line, or empty: refuses the renamed parameters — the common ones and the planner's
  /// own `renamed` under ~`planner_ns`/ — then reads the params (goals, rates, ages).
  /// `robot_radius_m`: the global path's clearance (the planner's footprint and margin).
  std::string configure(const std::string& planner_ns = "", const RenamedParams& renamed = {},
                        double robot_radius_m = 0.35);
  void run(const Planner& planner, const Halt& halt);
  double goalTolerance() const { return goal_tolerance_m_; }
  double controlPeriod() const { return 1.0 / control_rate_hz_; }

 private:
  using ActionServer = actionlib::SimpleActionServer<kiwi_controller::NavigateToAction>;
  void publishStatus(const std::string& s);
  void publishGoal();
  void publishGlobalPath();
  void publishMemory(const ros::Time& now);
  void onMap(const nav_msgs::OccupancyGrid& msg);
  void onActionGoal();
  void onActionPreempt();
  /// Ends the current goal: the sequence moves on; an action goal gets its result.
  void endGoal(std::uint8_t outcome, const std::string& reason, const ros::Time& now);
  void setGoals(const std::vector<planners::Pose2>& goals_odom);
  bool goalFromPose(const geometry_msgs::PoseStamped& pose, planners::Pose2& goal_odom, std::string& why) const;

  ros::NodeHandle& nh_;
  ros::NodeHandle& pnh_;
  std::string name_;
  double control_rate_hz_ = 10.0, scan_max_age_s_ = 0.5, limits_max_age_s_ = 0.5, goal_tolerance_m_ = 0.15;
  double goal_timeout_s_ = 0.0;
  double mount_x_ = 0.0, mount_y_ = 0.0, mount_yaw_ = 0.0;
  bool use_map_ = true;
  planners::Pose2 map_to_odom_ = planners::Pose2::Zero();  ///< odom's origin in map
  planners::Pose2 mapToOdom(const planners::Pose2& in_map) const;
  std::vector<planners::Pose2> goals_;
  std::size_t goal_index_ = 0;
  bool goal_changed_ = true;
  bool goal_started_ = false;           ///< the navigation session has this goal
  ros::Time goal_start_time_;
  double goal_start_distance_m_ = 0.0;
  nav_msgs::Odometry odom_;
  planners::PoseHistory odom_history_{128};  ///< ~2.5 s of odometry at 50 Hz: the scans' poses
  bool have_odom_ = false;
  ros::Time odom_rx_, scan_rx_, limits_rx_, last_memory_pub_;
  sensor_msgs::LaserScan scan_;
  bool have_scan_ = false, scan_fresh_ = false;
  planners::PlannerLimits limits_;
  bool have_limits_ = false;
  std::string limits_error_;
  std::unique_ptr<planners::NavigationSession> nav_;
  std::vector<float> ranges_;
  ros::Publisher cmd_pub_, status_pub_, goal_pub_, path_pub_, global_path_pub_, memory_pub_;
  ros::Subscriber odom_sub_, scan_sub_, limits_sub_, goal_sub_, map_sub_;
  std::unique_ptr<ActionServer> action_;
  bool action_goal_ = false;            ///< the current goal came from the action
  std::string last_status_;
  double distance_m_ = 0.0;             ///< odometry path length, for the action's result
  planners::Pose2 last_pose_ = planners::Pose2::Zero();
  bool have_last_pose_ = false;
  std::size_t goals_given_up_ = 0;      ///< goals of the current sequence ended without reaching them
};

/// What a planner node says about itself; startPlannerNode does the rest of the start.
struct PlannerNodeSpec {
  const char* name;           ///< executable and node name
  const char* summary;        ///< the usage's description lines (each ending in \n)
  const char* own_params;     ///< its own parameter line(s) for --help (ending in \n)
  const char* params_ns;      ///< its parameters' namespace under ~
  RenamedParams renamed;      ///< its parameters renamed with units (refused by old name)
  double robot_radius_m;      ///< its footprint default
  double safety_margin_m;     ///< its margin default (the global path keeps ≤ 0.03 m of it too)
};

/// --help (before ros::init: no master needed), ros::init, the node handles and the common
/// parameters. `exit_code` ≥ 0: main returns it (help printed, or a parameter refused).
struct PlannerNodeStart {
  int exit_code = -1;
  std::unique_ptr<ros::NodeHandle> nh, pnh;
  std::unique_ptr<PlannerNodeIo> io;
};
PlannerNodeStart startPlannerNode(int argc, char** argv, const PlannerNodeSpec& spec);

}  // namespace kiwi_controller

#include "planner_ros_common.hpp"

#include <cmath>

namespace kiwi_controller {

namespace {
std::string copySet(const std::vector<kiwi_controller::HalfSpace>& rows, const char* name, HalfSpaceSet& out) {
  out.clear();
  if (rows.empty()) return std::string("limits.") + name + ": empty";
  if (static_cast<int>(rows.size()) > HalfSpaceSet::kMaxRows)
    return std::string("limits.") + name + ": " + std::to_string(rows.size()) + " rows, at most " +
           std::to_string(HalfSpaceSet::kMaxRows);
  for (const auto& r : rows) {
    const Eigen::Vector3d n(r.normal[0], r.normal[1], r.normal[2]);
    if (!n.allFinite() || !std::isfinite(r.offset)) return std::string("limits.") + name + ": non-finite row";
    out.add(n, r.offset, ConstraintKind::kNone, r.wheel == 0 ? -1 : r.wheel - 1);
  }
  return {};
}
}  // namespace

std::string limitsFromMessage(const kiwi_controller::Limits& msg, planners::PlannerLimits& out) {
  std::string e = copySet(msg.velocity_space, "velocity_space", out.velocity_space);
  if (!e.empty()) return e;
  e = copySet(msg.acceleration_space, "acceleration_space", out.acceleration_space);
  if (!e.empty()) return e;
  out.measured_twist = Twist(msg.measured_twist.x, msg.measured_twist.y, msg.measured_twist.z);
  return {};
}

void scanToBasePoints(const sensor_msgs::LaserScan& scan, double mount_x, double mount_y, double mount_yaw,
                      std::vector<Eigen::Vector2d>& points) {
  points.clear();
  const double c = std::cos(mount_yaw), s = std::sin(mount_yaw);
  for (std::size_t i = 0; i < scan.ranges.size(); ++i) {
    const double r = scan.ranges[i];
    if (!std::isfinite(r) || r < scan.range_min || r > scan.range_max) continue;
    const double a = scan.angle_min + static_cast<double>(i) * scan.angle_increment;
    const double lx = r * std::cos(a), ly = r * std::sin(a);
    points.emplace_back(mount_x + c * lx - s * ly, mount_y + s * lx + c * ly);
  }
}

void poseTwistFromOdometry(const nav_msgs::Odometry& odom, planners::Pose2& pose, Twist& twist) {
  const auto& q = odom.pose.pose.orientation;
  const double yaw = std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
  pose = planners::Pose2(odom.pose.pose.position.x, odom.pose.pose.position.y, yaw);
  twist = Twist(odom.twist.twist.linear.x, odom.twist.twist.linear.y, odom.twist.twist.angular.z);
}

}  // namespace kiwi_controller

#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/world/world_yaml.hpp"

#include <geometry_msgs/Twist.h>
#include <nav_msgs/Path.h>
#include <std_msgs/String.h>
#include <visualization_msgs/Marker.h>

namespace kiwi_controller {

namespace {
double yawOf(const geometry_msgs::Quaternion& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}
}  // namespace

std::string gridFromMessage(const nav_msgs::OccupancyGrid& msg, world::OccupancyGrid& out) {
  const auto& info = msg.info;
  if (!(info.resolution > 0.0f) || !std::isfinite(info.resolution)) return "map: info.resolution must be > 0";
  if (info.width == 0 || info.height == 0) return "map: info.width and info.height must be > 0";
  if (msg.data.size() != static_cast<std::size_t>(info.width) * info.height)
    return "map: data has " + std::to_string(msg.data.size()) + " cells, info says " + std::to_string(info.width) +
           " x " + std::to_string(info.height);
  out.width = static_cast<int>(info.width);
  out.height = static_cast<int>(info.height);
  out.resolution_m = info.resolution;
  out.origin = Eigen::Vector3d(info.origin.position.x, info.origin.position.y, yawOf(info.origin.orientation));
  out.cells.assign(msg.data.begin(), msg.data.end());
  return {};
}

world::LaserParams laserFromScan(const sensor_msgs::LaserScan& scan, double mount_x, double mount_y,
                                 double mount_yaw) {
  world::LaserParams l;
  l.beam_count = static_cast<int>(scan.ranges.size());
  l.angle_min_rad = scan.angle_min;
  l.angle_max_rad = scan.angle_min + scan.angle_increment * std::max(0, l.beam_count - 1);
  l.range_min_m = scan.range_min;
  l.range_max_m = scan.range_max;
  l.noise_stddev_m = 0.0;
  l.mount_xy_m = Eigen::Vector2d(mount_x, mount_y);
  l.mount_yaw_rad = mount_yaw;
  return l;
}

PlannerNodeStart startPlannerNode(int argc, char** argv, const PlannerNodeSpec& spec) {
  PlannerNodeStart start;
  const std::string usage = std::string("usage: ") + spec.name + " [ROS remappings]\n" + spec.summary +
                            kPlannerNodeIoHelp + spec.own_params;
  if (cli::printHelpIfAsked(argc, argv, usage.c_str())) {
    start.exit_code = 0;
    return start;
  }
  ros::init(argc, argv, spec.name);
  start.nh = std::make_unique<ros::NodeHandle>();
  start.pnh = std::make_unique<ros::NodeHandle>("~");
  // The global path's clearance (globalPathRadius); ~global/robot_radius_m overrides.
  double radius = spec.robot_radius_m, margin = spec.safety_margin_m;
  start.pnh->param(std::string(spec.params_ns) + "/robot_radius_m", radius, radius);
  start.pnh->param(std::string(spec.params_ns) + "/safety_margin_m", margin, margin);
  radius = planners::globalPathRadius(radius, margin);
  start.io = std::make_unique<PlannerNodeIo>(*start.nh, *start.pnh, spec.name);
  const std::string error = start.io->configure(spec.params_ns, spec.renamed, radius);
  if (!error.empty()) {
    ROS_FATAL("%s: %s", spec.name, error.c_str());
    start.exit_code = 1;
  }
  return start;
}

PlannerNodeIo::PlannerNodeIo(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& name)
    : nh_(nh), pnh_(pnh), name_(name) {}

std::string PlannerNodeIo::configure(const std::string& planner_ns, const RenamedParams& renamed,
                                     double robot_radius_m) {
  const std::string common = refuseRenamedParams(pnh_, {{"control_rate", "control_rate_hz"},
                                                        {"scan_max_age", "scan_max_age_s"},
                                                        {"limits_max_age", "limits_max_age_s"},
                                                        {"goal_tolerance", "goal_tolerance_m"}});
  const std::string own = refuseRenamedParams(ros::NodeHandle(pnh_, planner_ns), renamed);
  if (!common.empty() || !own.empty()) return common + (common.empty() || own.empty() ? "" : "; ") + own;
  pnh_.param("control_rate_hz", control_rate_hz_, 10.0);
  pnh_.param("scan_max_age_s", scan_max_age_s_, 0.5);
  pnh_.param("limits_max_age_s", limits_max_age_s_, 0.5);
  pnh_.param("goal_tolerance_m", goal_tolerance_m_, 0.15);
  pnh_.param("goal_timeout_s", goal_timeout_s_, 0.0);
  pnh_.param("use_map", use_map_, true);
  if (!(control_rate_hz_ > 0.0)) return "~control_rate_hz: must be > 0";
  if (!(scan_max_age_s_ > 0.0)) return "~scan_max_age_s: must be > 0";
  if (!(limits_max_age_s_ > 0.0)) return "~limits_max_age_s: must be > 0";
  if (!(goal_tolerance_m_ > 0.0)) return "~goal_tolerance_m: must be > 0";
  if (!(goal_timeout_s_ >= 0.0)) return "~goal_timeout_s: must be >= 0 (0 = no timeout)";
  std::vector<double> mount;
  if (pnh_.getParam("laser_mount", mount)) {
    if (mount.size() != 3) return "~laser_mount: needs [x, y, yaw_deg]";
    mount_x_ = mount[0];
    mount_y_ = mount[1];
    mount_yaw_ = mount[2] * M_PI / 180.0;
  }

  planners::NavigationParams np;
  np.global.robot_radius_m = robot_radius_m;
  np.global.inflation_radius_m = std::max(np.global.inflation_radius_m, robot_radius_m + 0.25);
  ros::NodeHandle g(pnh_, "global"), r(pnh_, "route"), m(pnh_, "memory");
  g.param("robot_radius_m", np.global.robot_radius_m, np.global.robot_radius_m);
  g.param("inflation_radius_m", np.global.inflation_radius_m, np.global.inflation_radius_m);
  g.param("cost_weight", np.global.cost_weight, np.global.cost_weight);
  g.param("unknown_is_lethal", np.global.unknown_is_lethal, np.global.unknown_is_lethal);
  r.param("lookahead_m", np.route.follower.lookahead_m, np.route.follower.lookahead_m);
  r.param("blocked_check_period_s", np.route.blocked_check_period_s, np.route.blocked_check_period_s);
  r.param("give_up_after_s", np.route.give_up_after_s, np.route.give_up_after_s);
  r.param("carrot_in_sight", np.route.carrot_in_sight, np.route.carrot_in_sight);
  r.param("sight_radius_m", np.route.sight_radius_m, np.route.sight_radius_m);
  m.param("enabled", np.use_memory, np.use_memory);
  m.param("persistence_s", np.memory.persistence_s, np.memory.persistence_s);
  m.param("max_points", np.memory.max_points, np.memory.max_points);
  std::string e = planners::validate(np);
  if (!e.empty()) return "~" + e;
  nav_ = std::make_unique<planners::NavigationSession>(np);

  std::string goal_file;
  XmlRpc::XmlRpcValue list;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  if (pnh_.getParam("goal_file", goal_file) && !goal_file.empty()) {
    std::vector<Eigen::Vector3d> goals;
    e = world::loadGoalFile(goal_file, goals, &start);
    if (!e.empty()) return "~goal_file: " + e;
    goals_.assign(goals.begin(), goals.end());
  } else if (pnh_.getParam("goals", list)) {
    if (list.getType() != XmlRpc::XmlRpcValue::TypeArray) return "~goals: needs a list of [x, y, yaw_deg]";
    for (int i = 0; i < list.size(); ++i) {
      XmlRpc::XmlRpcValue& gl = list[i];
      if (gl.getType() != XmlRpc::XmlRpcValue::TypeArray || (gl.size() != 2 && gl.size() != 3))
        return "~goals/" + std::to_string(i) + ": needs [x, y] or [x, y, yaw_deg]";
      double v[3] = {0, 0, 0};
      for (int k = 0; k < gl.size(); ++k) {
        if (gl[k].getType() == XmlRpc::XmlRpcValue::TypeDouble) v[k] = static_cast<double>(gl[k]);
        else if (gl[k].getType() == XmlRpc::XmlRpcValue::TypeInt) v[k] = static_cast<int>(gl[k]);
        else return "~goals/" + std::to_string(i) + ": not a number";
      }
      goals_.emplace_back(v[0], v[1], v[2] * M_PI / 180.0);
    }
  }
  std::vector<double> start_param;
  if (pnh_.getParam("start", start_param)) {
    if (start_param.size() != 3) return "~start: needs [x, y, yaw_deg]";
    start = Eigen::Vector3d(start_param[0], start_param[1], start_param[2] * M_PI / 180.0);
  }
  map_to_odom_ = start;
  nav_->setOdomInMap(map_to_odom_);
  for (auto& goal : goals_) goal = mapToOdom(goal);

  cmd_pub_ = nh_.advertise<geometry_msgs::Twist>("cmd_vel", 1);
  status_pub_ = pnh_.advertise<std_msgs::String>("status", 5, true);
  goal_pub_ = pnh_.advertise<geometry_msgs::PoseStamped>("goal", 1, true);
  path_pub_ = pnh_.advertise<nav_msgs::Path>("path", 1);
  global_path_pub_ = pnh_.advertise<nav_msgs::Path>("global_path", 1, true);
  memory_pub_ = pnh_.advertise<visualization_msgs::Marker>("obstacle_memory", 1);
  odom_sub_ = nh_.subscribe<nav_msgs::Odometry>("odom", 10, [this](const nav_msgs::Odometry::ConstPtr& msg) {
    odom_ = *msg;
    have_odom_ = true;
    planners::Pose2 pose;
    Twist twist;
    poseTwistFromOdometry(*msg, pose, twist);
    odom_history_.add(msg->header.stamp.toSec(), pose);
    odom_rx_ = ros::Time::now();
  });
  scan_sub_ = nh_.subscribe<sensor_msgs::LaserScan>("scan", 2, [this](const sensor_msgs::LaserScan::ConstPtr& msg) {
    scan_ = *msg;
    have_scan_ = true;
    scan_fresh_ = true;
    scan_rx_ = ros::Time::now();
  });
  limits_sub_ = nh_.subscribe<kiwi_controller::Limits>("kiwi_controller/limits", 2,
      [this](const kiwi_controller::Limits::ConstPtr& msg) {
        limits_error_ = limitsFromMessage(*msg, limits_);
        have_limits_ = limits_error_.empty();
        limits_rx_ = ros::Time::now();
      });
  if (use_map_)
    map_sub_ = nh_.subscribe<nav_msgs::OccupancyGrid>("map", 1,
        [this](const nav_msgs::OccupancyGrid::ConstPtr& msg) { onMap(*msg); });
  goal_sub_ = nh_.subscribe<geometry_msgs::PoseStamped>("move_base_simple/goal", 1,
      [this](const geometry_msgs::PoseStamped::ConstPtr& msg) {
        planners::Pose2 goal;
        std::string why;
        if (!goalFromPose(*msg, goal, why)) {
          ROS_ERROR("%s: move_base_simple/goal refused: %s", name_.c_str(), why.c_str());
          return;
        }
        if (action_goal_ && action_->isActive()) endGoal(NavigateToResult::CANCELLED, "replaced by move_base_simple/goal", ros::Time::now());
        setGoals({goal});
      });
  action_ = std::make_unique<ActionServer>(nh_, "navigate_to", false);
  action_->registerGoalCallback([this] { onActionGoal(); });
  action_->registerPreemptCallback([this] { onActionPreempt(); });
  action_->start();
  ROS_INFO("%s: odom's origin at (%.2f, %.2f, %.1f deg) in map", name_.c_str(), map_to_odom_.x(),
           map_to_odom_.y(), map_to_odom_.z() * 180.0 / M_PI);
  ROS_INFO("%s: %zu goals, control %.1f Hz, scan max age %.2f s, limits max age %.2f s, tolerance %.2f m, %s, "
           "obstacle memory %s", name_.c_str(), goals_.size(), control_rate_hz_, scan_max_age_s_, limits_max_age_s_,
           goal_tolerance_m_, use_map_ ? "global path on `map`" : "no map", np.use_memory ? "on" : "off");
  publishGoal();
  return {};
}

bool PlannerNodeIo::goalFromPose(const geometry_msgs::PoseStamped& msg, planners::Pose2& goal, std::string& why) const {
  const auto& p = msg.pose.position;
  const auto& q = msg.pose.orientation;
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(q.z) || !std::isfinite(q.w)) {
    why = "non-finite pose";
    return false;
  }
  const planners::Pose2 g(p.x, p.y, (q.z == 0.0 && q.w == 0.0) ? 0.0 : yawOf(q));
  const std::string& frame = msg.header.frame_id;
  if (frame.empty() || frame == "map" || frame == "/map") goal = mapToOdom(g);
  else if (frame == "odom" || frame == "/odom") goal = g;
  else {
    why = "frame '" + frame + "' (map or odom)";
    return false;
  }
  return true;
}

void PlannerNodeIo::setGoals(const std::vector<planners::Pose2>& goals_odom) {
  goals_ = goals_odom;
  goal_index_ = 0;
  goals_given_up_ = 0;
  goal_changed_ = true;
  goal_started_ = false;
  nav_->clearGoal();
  publishGoal();
  publishGlobalPath();
}

void PlannerNodeIo::onMap(const nav_msgs::OccupancyGrid& msg) {
  world::OccupancyGrid grid;
  std::string e = gridFromMessage(msg, grid);
  if (e.empty() && !msg.header.frame_id.empty() && msg.header.frame_id != "map")
    e = "map: frame '" + msg.header.frame_id + "', needs map";
  if (e.empty()) e = nav_->setMap(grid);
  if (!e.empty()) {
    ROS_ERROR("%s: %s (driving straight at goals)", name_.c_str(), e.c_str());
    return;
  }
  ROS_INFO("%s: map %d x %d at %.3f m: global paths on", name_.c_str(), grid.width, grid.height, grid.resolution_m);
  goal_started_ = false;  // the current goal gets a path on the new map
}

void PlannerNodeIo::onActionGoal() {
  const auto goal = action_->acceptNewGoal();
  planners::Pose2 g;
  std::string why;
  if (!goalFromPose(goal->target_pose, g, why)) {
    NavigateToResult r;
    r.outcome = NavigateToResult::BAD_GOAL;
    r.reason = why;
    action_->setAborted(r, why);
    return;
  }
  setGoals({g});
  action_goal_ = true;
  goal_start_time_ = ros::Time::now();
  goal_start_distance_m_ = distance_m_;
}

void PlannerNodeIo::onActionPreempt() {
  // No new goal came with it: a cancel. The run loop brakes (no goal left).
  endGoal(NavigateToResult::CANCELLED, "cancelled", ros::Time::now());
  setGoals({});
}

void PlannerNodeIo::endGoal(std::uint8_t outcome, const std::string& reason, const ros::Time& now) {
  if (action_goal_ && action_->isActive()) {
    NavigateToResult r;
    r.outcome = outcome;
    r.reason = reason;
    r.time_s = (now - goal_start_time_).toSec();
    r.distance_m = distance_m_ - goal_start_distance_m_;
    if (outcome == NavigateToResult::REACHED) action_->setSucceeded(r);
    else if (outcome == NavigateToResult::CANCELLED) action_->setPreempted(r, reason);
    else action_->setAborted(r, reason);
  }
  action_goal_ = false;
  if (outcome != NavigateToResult::REACHED && goal_index_ < goals_.size()) ++goals_given_up_;
  if (outcome != NavigateToResult::REACHED && goal_index_ < goals_.size())
    ROS_WARN("%s: goal %zu (%.2f, %.2f) given up: %s", name_.c_str(), goal_index_ + 1, goals_[goal_index_].x(),
             goals_[goal_index_].y(), reason.c_str());
  ++goal_index_;
  goal_changed_ = true;
  goal_started_ = false;
  goal_start_time_ = now;
  goal_start_distance_m_ = distance_m_;
  nav_->clearGoal();
  publishGoal();
  publishGlobalPath();
}

planners::Pose2 PlannerNodeIo::mapToOdom(const planners::Pose2& g) const {
  const double c = std::cos(map_to_odom_.z()), s = std::sin(map_to_odom_.z());
  const double dx = g.x() - map_to_odom_.x(), dy = g.y() - map_to_odom_.y();
  return planners::Pose2(c * dx + s * dy, -s * dx + c * dy, g.z() - map_to_odom_.z());
}

void PlannerNodeIo::publishStatus(const std::string& s) {
  if (s == last_status_) return;
  last_status_ = s;
  std_msgs::String msg;
  msg.data = s;
  status_pub_.publish(msg);
}

namespace {
geometry_msgs::PoseStamped poseStamped(const std_msgs::Header& header, double x, double y, double yaw) {
  geometry_msgs::PoseStamped ps;
  ps.header = header;
  ps.pose.position.x = x;
  ps.pose.position.y = y;
  ps.pose.orientation.z = std::sin(0.5 * yaw);
  ps.pose.orientation.w = std::cos(0.5 * yaw);
  return ps;
}
}  // namespace

void PlannerNodeIo::publishGoal() {
  if (goal_index_ >= goals_.size()) return;
  std_msgs::Header h;
  h.frame_id = "odom";
  h.stamp = ros::Time::now();
  goal_pub_.publish(poseStamped(h, goals_[goal_index_].x(), goals_[goal_index_].y(), goals_[goal_index_].z()));
}

void PlannerNodeIo::publishGlobalPath() {
  nav_msgs::Path path;
  path.header.frame_id = "map";
  path.header.stamp = ros::Time::now();
  for (const Eigen::Vector2d& p : nav_->pathMap().points) path.poses.push_back(poseStamped(path.header, p.x(), p.y(), 0.0));
  global_path_pub_.publish(path);
}

void PlannerNodeIo::publishMemory(const ros::Time& now) {
  if (memory_pub_.getNumSubscribers() == 0 || (now - last_memory_pub_).toSec() < 0.5) return;
  last_memory_pub_ = now;
  visualization_msgs::Marker m;
  m.header.frame_id = "odom";
  m.header.stamp = now;
  m.ns = "obstacle_memory";
  m.type = visualization_msgs::Marker::POINTS;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = 0.05;
  m.color.r = 1.0f;
  m.color.g = 0.5f;
  m.color.a = 0.8f;
  for (const planners::ObstacleMemory::Point& p : nav_->memory().points()) {
    geometry_msgs::Point q;
    q.x = p.odom.x();
    q.y = p.odom.y();
    m.points.push_back(q);
  }
  memory_pub_.publish(m);
}

Twist brakingCommand(const planners::PlannerLimits& limits, double period_s) {
  const Twist& qm = limits.measured_twist;
  if (qm.norm() < 1e-9) return Twist::Zero();
  const RayResult r = castRay(limits.acceleration_space, -qm / period_s);
  const double s = r.entered ? std::min(1.0, r.scale) : 1.0;
  return (1.0 - s) * qm;
}

void PlannerNodeIo::run(const Planner& planner, const Halt& halt) {
  ros::Rate rate(control_rate_hz_);
  // The stop command: braking inside φ_a while the limits are fresh, else zero (the
  // controller then brakes on its own at the largest safe deceleration).
  auto stop = [&](const ros::Time& now) {
    geometry_msgs::Twist cmd;
    if (have_limits_ && (now - limits_rx_).toSec() <= limits_max_age_s_) {
      const Twist q = brakingCommand(limits_, 1.0 / control_rate_hz_);
      cmd.linear.x = q.x();
      cmd.linear.y = q.y();
      cmd.angular.z = q.z();
    }
    return cmd;
  };
  while (ros::ok()) {
    ros::spinOnce();
    const ros::Time now = ros::Time::now();
    Inputs in;
    in.now = now;
    if (have_odom_) {
      poseTwistFromOdometry(odom_, in.pose, in.twist);
      if (have_last_pose_) distance_m_ += (in.pose.head<2>() - last_pose_.head<2>()).norm();
      last_pose_ = in.pose;
      have_last_pose_ = true;
      if (have_scan_ && scan_fresh_) {
        // The scan's pose: odometry at the scan's stamp (the robot moves while it ages).
        ranges_.assign(scan_.ranges.begin(), scan_.ranges.end());
        planners::Pose2 scan_pose = in.pose;
        odom_history_.at(scan_.header.stamp.toSec(), scan_pose);
        const std::string e = nav_->addScan(scan_.header.stamp.toSec(), scan_pose,
                                            laserFromScan(scan_, mount_x_, mount_y_, mount_yaw_), ranges_);
        if (!e.empty()) ROS_ERROR_THROTTLE(5.0, "%s: scan refused by the obstacle memory: %s", name_.c_str(), e.c_str());
        scan_fresh_ = false;
      }
    }
    std::string why;
    // Ages are measured from the scan's own stamp (the pose time it was taken at).
    if (!have_odom_) why = "waiting for odom";
    else if (!have_scan_) why = "waiting for scan";
    else if (!have_limits_) why = limits_error_.empty() ? "waiting for kiwi_controller/limits" : limits_error_;
    else if ((now - scan_.header.stamp).toSec() > scan_max_age_s_)
      why = "stopped: scan " + std::to_string((now - scan_.header.stamp).toSec()) + " s old";
    else if ((now - limits_rx_).toSec() > limits_max_age_s_) why = "stopped: limits stale";
    else if (goal_index_ >= goals_.size())
      why = goals_.empty() ? "idle: no goal"
            : goals_given_up_ == 0 ? "done: all goals reached"
                                   : "done: " + std::to_string(goals_.size() - goals_given_up_) + " of " +
                                         std::to_string(goals_.size()) + " goals reached";
    if (why.empty() && !goal_started_) {
      std::string reason;
      goal_started_ = true;
      goal_start_time_ = now;
      goal_start_distance_m_ = distance_m_;
      if (!nav_->startGoal(now.toSec(), in.pose, goals_[goal_index_], reason)) {
        endGoal(NavigateToResult::NO_PATH, "no path: " + reason, now);
        continue;
      }
      publishGlobalPath();
    }
    if (why.empty() && goal_timeout_s_ > 0.0 && (now - goal_start_time_).toSec() > goal_timeout_s_) {
      endGoal(NavigateToResult::TIMEOUT, "not reached within " + std::to_string(goal_timeout_s_) + " s", now);
      continue;
    }
    if (!why.empty()) {
      halt(why);
      goal_changed_ = true;  // the planner starts the goal afresh when the inputs return
      cmd_pub_.publish(stop(now));
      publishStatus(why);
      rate.sleep();
      continue;
    }
    planners::NavigationStep step;
    nav_->update(now.toSec(), in.pose, step);
    if (step.failed) {
      endGoal(NavigateToResult::NO_PATH, step.reason, now);
      continue;
    }
    if (step.replanned) publishGlobalPath();
    publishMemory(now);
    in.time_s = now.toSec();
    in.limits = &limits_;
    in.obstacles_base = step.obstacles_base;
    in.obstacles_stamp_s = scan_.header.stamp.toSec();
    in.goal = step.local_goal;
    in.target = goals_[goal_index_];
    in.new_goal = goal_changed_;
    in.final_goal = step.final;
    in.stop_distance_m = step.remaining_m;
    in.path = &nav_->pathOdom();
    in.path_changed = goal_changed_ || step.replanned;
    in.blind_sector = std::abs(scan_.angle_increment) * static_cast<double>(scan_.ranges.size()) < 2.0 * M_PI - 1e-3;
    goal_changed_ = false;
    Outputs out;
    planner(in, out);
    geometry_msgs::Twist cmd;
    cmd.linear.x = out.command.x();
    cmd.linear.y = out.command.y();
    cmd.angular.z = out.command.z();
    cmd_pub_.publish(out.goal_reached ? stop(now) : cmd);
    if (!out.path.empty()) {
      nav_msgs::Path path;
      path.header.frame_id = "odom";
      path.header.stamp = now;
      for (const auto& p : out.path) path.poses.push_back(poseStamped(path.header, p.x(), p.y(), p.z()));
      path_pub_.publish(path);
    }
    if (action_goal_ && action_->isActive()) {
      NavigateToFeedback fb;
      fb.distance_remaining_m = step.remaining_m;
      const Eigen::Vector2d ahead = step.local_goal.head<2>() - in.pose.head<2>();
      const double heading_body = std::atan2(ahead.y(), ahead.x()) - in.pose.z();
      fb.top_speed_mps = planners::linearReserveAtAngular(limits_.velocity_space, heading_body, 0.0);
      fb.state = last_status_;
      action_->publishFeedback(fb);
    }
    if (out.goal_reached && step.final) {
      ROS_INFO("%s: goal %zu (%.2f, %.2f) reached", name_.c_str(), goal_index_ + 1, goals_[goal_index_].x(),
               goals_[goal_index_].y());
      endGoal(NavigateToResult::REACHED, "", now);
    }
    if (goal_index_ < goals_.size())
      publishStatus("goal " + std::to_string(goal_index_ + 1) + "/" + std::to_string(goals_.size()) + ": " + out.detail);
    rate.sleep();
  }
}

}  // namespace kiwi_controller

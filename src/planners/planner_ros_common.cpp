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

#include "kiwi_controller/world/world_yaml.hpp"

#include <geometry_msgs/Twist.h>
#include <nav_msgs/Path.h>
#include <std_msgs/String.h>

namespace kiwi_controller {

PlannerNodeIo::PlannerNodeIo(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& name)
    : nh_(nh), pnh_(pnh), name_(name) {}

std::string PlannerNodeIo::configure(const std::string& planner_ns, const RenamedParams& renamed) {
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
  if (!(control_rate_hz_ > 0.0)) return "~control_rate_hz: must be > 0";
  if (!(scan_max_age_s_ > 0.0)) return "~scan_max_age_s: must be > 0";
  if (!(limits_max_age_s_ > 0.0)) return "~limits_max_age_s: must be > 0";
  if (!(goal_tolerance_m_ > 0.0)) return "~goal_tolerance_m: must be > 0";
  std::vector<double> mount;
  if (pnh_.getParam("laser_mount", mount)) {
    if (mount.size() != 3) return "~laser_mount: needs [x, y, yaw_deg]";
    mount_x_ = mount[0];
    mount_y_ = mount[1];
    mount_yaw_ = mount[2] * M_PI / 180.0;
  }
  std::string goal_file;
  XmlRpc::XmlRpcValue list;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  if (pnh_.getParam("goal_file", goal_file) && !goal_file.empty()) {
    std::vector<Eigen::Vector3d> goals;
    const std::string e = world::loadGoalFile(goal_file, goals, &start);
    if (!e.empty()) return "~goal_file: " + e;
    goals_.assign(goals.begin(), goals.end());
  } else if (pnh_.getParam("goals", list)) {
    if (list.getType() != XmlRpc::XmlRpcValue::TypeArray) return "~goals: needs a list of [x, y, yaw_deg]";
    for (int i = 0; i < list.size(); ++i) {
      XmlRpc::XmlRpcValue& g = list[i];
      if (g.getType() != XmlRpc::XmlRpcValue::TypeArray || (g.size() != 2 && g.size() != 3))
        return "~goals/" + std::to_string(i) + ": needs [x, y] or [x, y, yaw_deg]";
      double v[3] = {0, 0, 0};
      for (int k = 0; k < g.size(); ++k) {
        if (g[k].getType() == XmlRpc::XmlRpcValue::TypeDouble) v[k] = static_cast<double>(g[k]);
        else if (g[k].getType() == XmlRpc::XmlRpcValue::TypeInt) v[k] = static_cast<int>(g[k]);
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
  for (auto& g : goals_) g = mapToOdom(g);

  cmd_pub_ = nh_.advertise<geometry_msgs::Twist>("cmd_vel", 1);
  status_pub_ = pnh_.advertise<std_msgs::String>("status", 5, true);
  goal_pub_ = pnh_.advertise<geometry_msgs::PoseStamped>("goal", 1, true);
  path_pub_ = pnh_.advertise<nav_msgs::Path>("path", 1);
  odom_sub_ = nh_.subscribe<nav_msgs::Odometry>("odom", 5, [this](const nav_msgs::Odometry::ConstPtr& m) {
    odom_ = *m;
    have_odom_ = true;
    odom_rx_ = ros::Time::now();
  });
  scan_sub_ = nh_.subscribe<sensor_msgs::LaserScan>("scan", 2, [this](const sensor_msgs::LaserScan::ConstPtr& m) {
    scan_ = *m;
    have_scan_ = true;
    scan_rx_ = ros::Time::now();
  });
  limits_sub_ = nh_.subscribe<kiwi_controller::Limits>("kiwi_controller/limits", 2,
      [this](const kiwi_controller::Limits::ConstPtr& m) {
        limits_error_ = limitsFromMessage(*m, limits_);
        have_limits_ = limits_error_.empty();
        limits_rx_ = ros::Time::now();
      });
  goal_sub_ = nh_.subscribe<geometry_msgs::PoseStamped>("move_base_simple/goal", 1,
      [this](const geometry_msgs::PoseStamped::ConstPtr& m) {
        const auto& q = m->pose.orientation;
        const double yaw = std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
        const planners::Pose2 g(m->pose.position.x, m->pose.position.y, yaw);
        goals_ = {m->header.frame_id == "map" ? mapToOdom(g) : g};
        goal_index_ = 0;
        goal_changed_ = true;
        publishGoal();
      });
  ROS_INFO("%s: odom's origin at (%.2f, %.2f, %.1f deg) in map", name_.c_str(), map_to_odom_.x(),
           map_to_odom_.y(), map_to_odom_.z() * 180.0 / M_PI);
  ROS_INFO("%s: %zu goals, control %.1f Hz, scan max age %.2f s, limits max age %.2f s, tolerance %.2f m",
           name_.c_str(), goals_.size(), control_rate_hz_, scan_max_age_s_, limits_max_age_s_, goal_tolerance_m_);
  publishGoal();
  return {};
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

void PlannerNodeIo::publishGoal() {
  if (goal_index_ >= goals_.size()) return;
  geometry_msgs::PoseStamped g;
  g.header.frame_id = "odom";
  g.header.stamp = ros::Time::now();
  g.pose.position.x = goals_[goal_index_].x();
  g.pose.position.y = goals_[goal_index_].y();
  g.pose.orientation.z = std::sin(0.5 * goals_[goal_index_].z());
  g.pose.orientation.w = std::cos(0.5 * goals_[goal_index_].z());
  goal_pub_.publish(g);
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
    std::string why;
    // Ages are measured from the scan's own stamp (the pose time it was taken at).
    if (!have_odom_) why = "waiting for odom";
    else if (!have_scan_) why = "waiting for scan";
    else if (!have_limits_) why = limits_error_.empty() ? "waiting for kiwi_controller/limits" : limits_error_;
    else if ((now - scan_.header.stamp).toSec() > scan_max_age_s_)
      why = "stopped: scan " + std::to_string((now - scan_.header.stamp).toSec()) + " s old";
    else if ((now - limits_rx_).toSec() > limits_max_age_s_) why = "stopped: limits stale";
    else if (goal_index_ >= goals_.size()) why = goals_.empty() ? "idle: no goal" : "done: all goals reached";
    if (!why.empty()) {
      halt(why);
      goal_changed_ = true;  // the planner starts the goal afresh when the inputs return
      cmd_pub_.publish(stop(now));
      publishStatus(why);
      rate.sleep();
      continue;
    }
    Inputs in;
    in.now = now;
    poseTwistFromOdometry(odom_, in.pose, in.twist);
    scanToBasePoints(scan_, mount_x_, mount_y_, mount_yaw_, points_);
    in.limits = &limits_;
    in.points = &points_;
    in.scan_stamp_s = scan_.header.stamp.toSec();
    in.goal = goals_[goal_index_];
    in.new_goal = goal_changed_;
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
      for (const auto& p : out.path) {
        geometry_msgs::PoseStamped ps;
        ps.header = path.header;
        ps.pose.position.x = p.x();
        ps.pose.position.y = p.y();
        ps.pose.orientation.z = std::sin(0.5 * p.z());
        ps.pose.orientation.w = std::cos(0.5 * p.z());
        path.poses.push_back(ps);
      }
      path_pub_.publish(path);
    }
    if (out.goal_reached) {
      ROS_INFO("%s: goal %zu (%.2f, %.2f) reached", name_.c_str(), goal_index_ + 1, in.goal.x(), in.goal.y());
      ++goal_index_;
      goal_changed_ = true;
      publishGoal();
    }
    if (goal_index_ < goals_.size())
      publishStatus("goal " + std::to_string(goal_index_ + 1) + "/" + std::to_string(goals_.size()) + ": " + out.detail);
    rate.sleep();
  }
}

}  // namespace kiwi_controller

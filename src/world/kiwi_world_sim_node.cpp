// kiwi_world_sim: the 2D world around the simulated robot. Subscribes sim/ground_truth
// (the true pose), publishes `scan` (LaserScan, frame `laser`, stamped with the pose's
// time), `sim/collision` (std_msgs/Bool, true while the footprint overlaps an obstacle,
// published with every scan), the latched `map` (nav_msgs/OccupancyGrid, frame `map`: a
// map_server map as loaded, a world YAML's shapes rasterised at ~map_resolution_m), a latched
// `world/obstacles` MarkerArray (a world YAML's shapes; empty for a map), and the tf
// base_link → laser (static mount, re-stamped with each scan).
//
// Params: ~world_file (a world YAML, see world_yaml.hpp, or a map_server YAML — told apart by
// its `image` key; a map's occupied and unknown cells are solid, world_source.hpp),
// ~scan_rate_hz (default 10; scans are simulated on the newest pose at that rate), ~frame_id
// (default "laser"), ~start ([x, y, yaw_deg], default 0: where the simulator's origin — odom,
// where the robot starts — lies in the world's frame `map`; navigation_demo.launch loads the
// goal file's `start:` here), ~map_resolution_m (0.05: a world YAML's raster).
// The laser is the world YAML's `laser:` (a map: 0.5° beams over 360°, 0.05–8 m, at the
// centre); these override it: ~laser_fov_deg (centred on the mount's x axis, the beam spacing
// kept unless ~laser_increment_deg), ~laser_increment_deg, ~laser_range_max_m, ~laser_mount
// ([x, y, yaw_deg] in base_link, as the planners' ~laser_mount), ~robot_radius_m (the
// collision footprint; default the world YAML's robot_radius, a map 0.35).
// The world is in `map`; the simulator's ground truth is in odom (it starts at 0), so the
// laser and the collision check use start ∘ ground truth, and a static tf map → odom = start
// is published (with the odometry's drift, the robot in rviz is where odom thinks it is).
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/ros_common/renamed_params.hpp"
#include "kiwi_controller/world/world_source.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <std_msgs/Bool.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>

#include <cmath>
#include <cstdio>
#include <cstdint>
#include <string>
#include <vector>

using namespace kiwi_controller;

namespace {

visualization_msgs::MarkerArray obstacleMarkers(const world::World& w) {
  visualization_msgs::MarkerArray out;
  int id = 0;
  for (const auto& s : w.shapes()) {
    visualization_msgs::Marker m;
    m.header.frame_id = "map";
    m.ns = "obstacles";
    m.id = id++;
    m.action = visualization_msgs::Marker::ADD;
    m.pose.orientation.w = 1.0;
    m.color.r = 0.55f; m.color.g = 0.45f; m.color.b = 0.35f; m.color.a = 0.9f;
    if (s.kind == world::ShapeDescription::Kind::kCircle) {
      m.type = visualization_msgs::Marker::CYLINDER;
      m.pose.position.x = s.points[0].x();
      m.pose.position.y = s.points[0].y();
      m.pose.position.z = 0.25;
      m.scale.x = m.scale.y = 2.0 * s.radius_m;
      m.scale.z = 0.5;
    } else {
      m.type = visualization_msgs::Marker::LINE_STRIP;
      m.scale.x = std::max(0.03, s.thickness_m);
      std::vector<Eigen::Vector2d> pts = s.points;
      if (s.kind == world::ShapeDescription::Kind::kBox || s.closed) pts.push_back(s.points.front());
      for (const auto& p : pts) {
        geometry_msgs::Point gp;
        gp.x = p.x();
        gp.y = p.y();
        gp.z = 0.02;
        m.points.push_back(gp);
      }
    }
    out.markers.push_back(m);
  }
  return out;
}

nav_msgs::OccupancyGrid mapMessage(const world::OccupancyGrid& g, const ros::Time& now) {
  nav_msgs::OccupancyGrid m;
  m.header.frame_id = "map";
  m.header.stamp = now;
  m.info.map_load_time = now;
  m.info.resolution = static_cast<float>(g.resolution_m);
  m.info.width = static_cast<std::uint32_t>(g.width);
  m.info.height = static_cast<std::uint32_t>(g.height);
  m.info.origin.position.x = g.origin.x();
  m.info.origin.position.y = g.origin.y();
  m.info.origin.orientation.z = std::sin(0.5 * g.origin.z());
  m.info.origin.orientation.w = std::cos(0.5 * g.origin.z());
  m.data = g.cells;
  return m;
}

// The laser and footprint parameters that override the world file's. Empty or one line.
std::string applyLaserParams(const ros::NodeHandle& pnh, world::WorldFile& wf) {
  const std::string ns = pnh.getNamespace() + "/";
  double increment_deg = wf.laser.angleIncrement() * 180.0 / M_PI;
  const bool has_increment = pnh.getParam("laser_increment_deg", increment_deg);
  double fov_deg = world::laserFieldOfViewDeg(wf.laser);
  if (pnh.getParam("laser_fov_deg", fov_deg) || has_increment) {
    const std::string error = world::setLaserFieldOfView(wf.laser, fov_deg, increment_deg);
    if (!error.empty()) return ns + "laser_" + error;
  }
  double range_max_m = wf.laser.range_max_m;
  if (pnh.getParam("laser_range_max_m", range_max_m)) {
    wf.laser.range_max_m = range_max_m;
    const std::string error = wf.laser.validate();
    if (!error.empty()) return ns + "laser_range_max_m: " + error;
  }
  std::vector<double> mount;
  if (pnh.getParam("laser_mount", mount)) {
    if (mount.size() != 3) return ns + "laser_mount: needs [x, y, yaw_deg]";
    wf.laser.mount_xy_m = Eigen::Vector2d(mount[0], mount[1]);
    wf.laser.mount_yaw_rad = mount[2] * M_PI / 180.0;
  }
  double radius_m = wf.robot_radius_m;
  if (pnh.getParam("robot_radius_m", radius_m)) {
    if (!(radius_m > 0.0)) return ns + "robot_radius_m: must be > 0 (got " + std::to_string(radius_m) + ")";
    wf.robot_radius_m = radius_m;
  }
  return {};
}

const char* const kUsage =
    "usage: kiwi_world_sim [ROS remappings]\n"
    "       kiwi_world_sim --write-map WORLD.yaml OUT.yaml   (no ROS: the world's map as a map_server\n"
    "                      YAML + PGM, rasterised at 0.05 m; exit 0, or 1 with one line)\n"
    "  The 2D world around the simulated robot: a laser scan and a collision check on the\n"
    "  robot's true pose, the map, the obstacles for rviz. The world is a world YAML or a\n"
    "  map_server map (YAML + PGM/PNG).\n"
    "  in:  sim/ground_truth (nav_msgs/Odometry)\n"
    "  out: scan (sensor_msgs/LaserScan), sim/collision (std_msgs/Bool), map\n"
    "       (nav_msgs/OccupancyGrid, latched), world/obstacles (MarkerArray, latched),\n"
    "       tf base_link -> laser and map -> odom\n"
    "  Parameters: ~world_file, ~scan_rate_hz, ~frame_id, ~start, ~map_resolution_m,\n"
    "  ~laser_fov_deg, ~laser_increment_deg, ~laser_range_max_m, ~laser_mount,\n"
    "  ~robot_radius_m: docs/planners.md\n"
    "  \"World and laser\". In the demo: roslaunch kiwi_controller navigation_demo.launch\n";

}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;  // before ros::init: no master needed
  if (argc >= 2 && std::string(argv[1]) == "--write-map") {
    if (argc != 4) {
      std::fprintf(stderr, "kiwi_world_sim --write-map: needs WORLD.yaml OUT.yaml\n");
      return 2;
    }
    world::LoadedWorld loaded;
    std::string error = world::loadWorldOrMap(argv[2], loaded);
    if (error.empty()) error = world::writeMapServerYaml(loaded.map, argv[3]);
    if (!error.empty()) {
      std::fprintf(stderr, "kiwi_world_sim: %s\n", error.c_str());
      return 1;
    }
    std::printf("kiwi_world_sim: wrote %s (%d x %d cells of %.3f m)\n", argv[3], loaded.map.width, loaded.map.height,
                loaded.map.resolution_m);
    return 0;
  }
  ros::init(argc, argv, "kiwi_world_sim");
  ros::NodeHandle nh, pnh("~");
  std::string world_file, frame_id;
  double scan_rate_hz = 10.0;
  const std::string renamed = refuseRenamedParams(pnh, {{"scan_rate", "scan_rate_hz"}});
  if (!renamed.empty()) {
    ROS_FATAL("kiwi_world_sim: %s", renamed.c_str());
    return 1;
  }
  pnh.param<std::string>("world_file", world_file, "");
  pnh.param<std::string>("frame_id", frame_id, "laser");
  pnh.param("scan_rate_hz", scan_rate_hz, 10.0);
  if (world_file.empty()) {
    ROS_FATAL("~world_file: required (a world YAML, e.g. config/demo_world.yaml, or a map_server YAML)");
    return 1;
  }
  if (!(scan_rate_hz > 0.0)) {
    ROS_FATAL("~scan_rate_hz: must be > 0 (got %g)", scan_rate_hz);
    return 1;
  }
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  std::vector<double> start_param;
  if (pnh.getParam("start", start_param)) {
    if (start_param.size() != 3) {
      ROS_FATAL("~start: needs [x, y, yaw_deg]");
      return 1;
    }
    start = Eigen::Vector3d(start_param[0], start_param[1], start_param[2] * M_PI / 180.0);
  }
  double map_resolution_m = world::kWorldRasterResolutionM;
  pnh.param("map_resolution_m", map_resolution_m, map_resolution_m);
  if (!(map_resolution_m > 0.0)) {
    ROS_FATAL("~map_resolution_m: must be > 0 (got %g)", map_resolution_m);
    return 1;
  }
  world::LoadedWorld loaded;
  std::string error = world::loadWorldOrMap(world_file, loaded, map_resolution_m);
  if (error.empty()) error = applyLaserParams(pnh, loaded.file);
  if (!error.empty()) {
    ROS_FATAL("%s", error.c_str());
    return 1;
  }
  world::WorldFile& wf = loaded.file;
  if (loaded.format == world::WorldFormat::kMapServer)
    ROS_INFO("kiwi_world_sim: map %s, %d x %d cells of %.3f m", world_file.c_str(), loaded.map.width,
             loaded.map.height, loaded.map.resolution_m);
  else
    ROS_INFO("kiwi_world_sim: %zu obstacles from %s (map: %d x %d cells of %.3f m)", wf.world.shapes().size(),
             world_file.c_str(), loaded.map.width, loaded.map.height, loaded.map.resolution_m);
  ROS_INFO("kiwi_world_sim: laser %d beams over %.1f deg, range %.2f-%.2f m, noise %.3f m (seed %u), mount (%.2f, %.2f, %.1f deg), %g Hz; footprint radius %.2f m",
           wf.laser.beam_count, world::laserFieldOfViewDeg(wf.laser), wf.laser.range_min_m, wf.laser.range_max_m,
           wf.laser.noise_stddev_m, wf.laser.seed, wf.laser.mount_xy_m.x(), wf.laser.mount_xy_m.y(),
           wf.laser.mount_yaw_rad * 180.0 / M_PI, scan_rate_hz, wf.robot_radius_m);

  world::LaserSimulator laser(wf.laser);
  ros::Publisher scan_pub = nh.advertise<sensor_msgs::LaserScan>("scan", 5);
  ros::Publisher collision_pub = nh.advertise<std_msgs::Bool>("sim/collision", 5);
  ros::Publisher marker_pub = nh.advertise<visualization_msgs::MarkerArray>("world/obstacles", 1, true);
  marker_pub.publish(obstacleMarkers(wf.world));
  ros::Publisher map_pub = nh.advertise<nav_msgs::OccupancyGrid>("map", 1, true);
  map_pub.publish(mapMessage(loaded.map, ros::Time::now()));
  tf2_ros::TransformBroadcaster tf_pub;
  tf2_ros::StaticTransformBroadcaster static_tf_pub;
  {
    geometry_msgs::TransformStamped map_odom;
    map_odom.header.stamp = ros::Time::now();
    map_odom.header.frame_id = "map";
    map_odom.child_frame_id = "odom";
    map_odom.transform.translation.x = start.x();
    map_odom.transform.translation.y = start.y();
    map_odom.transform.rotation.z = std::sin(0.5 * start.z());
    map_odom.transform.rotation.w = std::cos(0.5 * start.z());
    static_tf_pub.sendTransform(map_odom);
  }
  ROS_INFO("kiwi_world_sim: the robot starts at (%.2f, %.2f, %.1f deg) in map", start.x(), start.y(),
           start.z() * 180.0 / M_PI);
  const double cs = std::cos(start.z()), ss = std::sin(start.z());

  nav_msgs::Odometry latest;
  bool have_pose = false;
  ros::Time last_scan_stamp;
  int collisions = 0;
  bool in_collision = false;
  ros::Subscriber sub = nh.subscribe<nav_msgs::Odometry>("sim/ground_truth", 5,
      [&](const nav_msgs::Odometry::ConstPtr& m) { latest = *m; have_pose = true; });

  sensor_msgs::LaserScan scan;
  scan.header.frame_id = frame_id;
  scan.angle_min = static_cast<float>(wf.laser.angle_min_rad);
  scan.angle_max = static_cast<float>(wf.laser.angle_max_rad);
  scan.angle_increment = static_cast<float>(wf.laser.angleIncrement());
  scan.scan_time = static_cast<float>(1.0 / scan_rate_hz);
  scan.time_increment = 0.0f;
  scan.range_min = static_cast<float>(wf.laser.range_min_m);
  scan.range_max = static_cast<float>(wf.laser.range_max_m);
  std::vector<float> ranges;

  ros::Rate rate(scan_rate_hz);
  while (ros::ok()) {
    ros::spinOnce();
    if (have_pose && latest.header.stamp != last_scan_stamp) {
      last_scan_stamp = latest.header.stamp;
      const auto& q = latest.pose.pose.orientation;
      const double yaw = std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
      const double ox = latest.pose.pose.position.x, oy = latest.pose.pose.position.y;
      const Eigen::Vector3d pose(start.x() + cs * ox - ss * oy, start.y() + ss * ox + cs * oy, start.z() + yaw);
      laser.scan(wf.world, pose, ranges);
      scan.header.stamp = latest.header.stamp;
      scan.ranges = ranges;
      scan_pub.publish(scan);

      geometry_msgs::TransformStamped mount;
      mount.header.stamp = latest.header.stamp;
      mount.header.frame_id = "base_link";
      mount.child_frame_id = frame_id;
      mount.transform.translation.x = wf.laser.mount_xy_m.x();
      mount.transform.translation.y = wf.laser.mount_xy_m.y();
      mount.transform.rotation.z = std::sin(0.5 * wf.laser.mount_yaw_rad);
      mount.transform.rotation.w = std::cos(0.5 * wf.laser.mount_yaw_rad);
      tf_pub.sendTransform(mount);

      std_msgs::Bool hit;
      hit.data = wf.world.collides(pose.head<2>(), wf.robot_radius_m);
      if (hit.data && !in_collision) {
        ++collisions;
        ROS_WARN("kiwi_world_sim: collision %d at (%.2f, %.2f)", collisions, pose.x(), pose.y());
      }
      in_collision = hit.data;
      collision_pub.publish(hit);
    }
    rate.sleep();
  }
  return 0;
}

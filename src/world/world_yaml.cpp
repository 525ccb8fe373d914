#include "kiwi_controller/world/world_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>

namespace kiwi_controller {
namespace world {

namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// A typo must not fall back to a default: every map's keys are checked against the ones
// its reader knows; the first stranger is named.
std::string unknownKey(const YAML::Node& node, const std::string& where, std::initializer_list<const char*> known) {
  if (!node || !node.IsMap()) return {};
  for (const auto& entry : node) {
    const std::string key = entry.first.as<std::string>();
    bool found = false;
    for (const char* k : known) found = found || key == k;
    if (!found) {
      std::string list;
      for (const char* k : known) list += std::string(list.empty() ? "" : ", ") + k;
      return (where.empty() ? "" : where + ".") + key + ": unknown key (known: " + list + ")";
    }
  }
  return {};
}

bool readPoint(const YAML::Node& node, Eigen::Vector2d& out) {
  if (!node || !node.IsSequence() || node.size() != 2) return false;
  out = Eigen::Vector2d(node[0].as<double>(), node[1].as<double>());
  return std::isfinite(out.x()) && std::isfinite(out.y());
}

std::string parseObstacle(const YAML::Node& node, std::size_t index, World& world) {
  const std::string where = "world.obstacles." + std::to_string(index);
  if (!node.IsMap() || !node["type"]) return where + ": needs a `type`";
  const std::string type = node["type"].as<std::string>();
  std::string unknown;
  if (type == "circle") unknown = unknownKey(node, where, {"type", "name", "thickness", "center", "radius"});
  else if (type == "segment") unknown = unknownKey(node, where, {"type", "name", "thickness", "from", "to"});
  else if (type == "polyline") unknown = unknownKey(node, where, {"type", "name", "thickness", "points", "closed"});
  else if (type == "box") unknown = unknownKey(node, where, {"type", "name", "thickness", "center", "size", "yaw_deg"});
  if (!unknown.empty()) return unknown;
  const std::string name = node["name"] ? node["name"].as<std::string>() : type + std::to_string(index);
  const double thickness = node["thickness"] ? node["thickness"].as<double>() : 0.0;
  if (!(thickness >= 0.0)) return where + ".thickness: must be >= 0";
  if (type == "circle") {
    Eigen::Vector2d c;
    if (!readPoint(node["center"], c)) return where + ".center: needs [x, y]";
    const double r = node["radius"] ? node["radius"].as<double>() : -1.0;
    if (!(r > 0.0)) return where + ".radius: must be > 0";
    world.addCircle(c, r, name);
  } else if (type == "segment") {
    Eigen::Vector2d a, b;
    if (!readPoint(node["from"], a) || !readPoint(node["to"], b)) return where + ": needs from: [x, y] and to: [x, y]";
    world.addSegment(a, b, name, thickness);
  } else if (type == "polyline") {
    const YAML::Node pts = node["points"];
    if (!pts || !pts.IsSequence() || pts.size() < 2) return where + ".points: needs at least two [x, y]";
    std::vector<Eigen::Vector2d> points;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      Eigen::Vector2d p;
      if (!readPoint(pts[i], p)) return where + ".points." + std::to_string(i) + ": needs [x, y]";
      points.push_back(p);
    }
    world.addPolyline(points, node["closed"] && node["closed"].as<bool>(), name, thickness);
  } else if (type == "box") {
    Eigen::Vector2d c, size;
    if (!readPoint(node["center"], c)) return where + ".center: needs [x, y]";
    if (!readPoint(node["size"], size) || !(size.x() > 0.0) || !(size.y() > 0.0))
      return where + ".size: needs [length_x, width_y] > 0";
    const double yaw = node["yaw_deg"] ? node["yaw_deg"].as<double>() * kDegToRad : 0.0;
    world.addBox(c, size, yaw, name);
  } else {
    return where + ".type: unknown `" + type + "` (circle, segment, polyline, box)";
  }
  return {};
}

std::string parseLaser(const YAML::Node& node, LaserParams& laser) {
  if (!node) return {};
  if (!node.IsMap()) return "laser: must be a map";
  const std::string unknown =
      unknownKey(node, "laser", {"fov_deg", "beam_count", "range_min", "range_max", "noise_stddev", "seed", "mount"});
  if (!unknown.empty()) return unknown;
  if (node["fov_deg"]) {
    const double fov = node["fov_deg"].as<double>() * kDegToRad;
    if (!(fov > 0.0)) return "laser.fov_deg: must be > 0";
    laser.beam_count = node["beam_count"] ? node["beam_count"].as<int>() : laser.beam_count;
    // A full circle must not repeat its first beam: the last beam stops one increment short.
    const bool full = std::abs(fov - 2.0 * 3.14159265358979323846) < 1e-9;
    laser.angle_min_rad = -0.5 * fov;
    laser.angle_max_rad = full ? 0.5 * fov - fov / laser.beam_count : 0.5 * fov;
  } else if (node["beam_count"]) {
    laser.beam_count = node["beam_count"].as<int>();
  }
  if (node["range_min"]) laser.range_min_m = node["range_min"].as<double>();
  if (node["range_max"]) laser.range_max_m = node["range_max"].as<double>();
  if (node["noise_stddev"]) laser.noise_stddev_m = node["noise_stddev"].as<double>();
  if (node["seed"]) laser.seed = node["seed"].as<unsigned int>();
  if (node["mount"]) {
    const YAML::Node m = node["mount"];
    if (!m.IsSequence() || m.size() != 3) return "laser.mount: needs [x, y, yaw_deg]";
    laser.mount_xy_m = Eigen::Vector2d(m[0].as<double>(), m[1].as<double>());
    laser.mount_yaw_rad = m[2].as<double>() * kDegToRad;
  }
  const std::string error = laser.validate();
  return error;
}

}  // namespace

std::string parseWorldYaml(const std::string& text, const std::string& source_name, WorldFile& out) {
  try {
    const YAML::Node root = YAML::Load(text);
    // A world file may carry a goal sequence too (start, goals: parseGoalYaml reads them).
    std::string unknown = unknownKey(root, "", {"world", "laser", "robot_radius", "start", "goals"});
    if (unknown.empty() && root["world"]) unknown = unknownKey(root["world"], "world", {"obstacles"});
    if (!unknown.empty()) return source_name + ": " + unknown;
    const YAML::Node obstacles = root["world"] ? root["world"]["obstacles"] : YAML::Node();
    if (!obstacles || !obstacles.IsSequence()) return source_name + ": world.obstacles: needs a list";
    out = WorldFile{};
    for (std::size_t i = 0; i < obstacles.size(); ++i) {
      const std::string error = parseObstacle(obstacles[i], i, out.world);
      if (!error.empty()) return source_name + ": " + error;
    }
    const std::string laser_error = parseLaser(root["laser"], out.laser);
    if (!laser_error.empty()) return source_name + ": " + laser_error;
    if (root["robot_radius"]) {
      out.robot_radius_m = root["robot_radius"].as<double>();
      if (!(out.robot_radius_m > 0.0)) return source_name + ": robot_radius: must be > 0";
    }
  } catch (const YAML::Exception& e) {
    return source_name + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
  }
  return {};
}

namespace {
std::string readFile(const std::string& path, std::string& text) {
  std::ifstream in(path);
  if (!in) return path + ": no such file";
  std::ostringstream ss;
  ss << in.rdbuf();
  text = ss.str();
  return {};
}
}  // namespace

std::string loadWorldFile(const std::string& path, WorldFile& out) {
  std::string text;
  const std::string error = readFile(path, text);
  return error.empty() ? parseWorldYaml(text, path, out) : error;
}

std::string parseGoalYaml(const std::string& text, const std::string& source_name,
                          std::vector<Eigen::Vector3d>& goals, Eigen::Vector3d* start) {
  try {
    const YAML::Node root = YAML::Load(text);
    // One file may hold the world and its goals (parseWorldYaml reads the rest).
    const std::string unknown = unknownKey(root, "", {"world", "laser", "robot_radius", "start", "goals"});
    if (!unknown.empty()) return source_name + ": " + unknown;
    if (start && root["start"]) {
      const YAML::Node s = root["start"];
      if (!s.IsSequence() || s.size() != 3) return source_name + ": start: needs [x, y, yaw_deg]";
      *start = Eigen::Vector3d(s[0].as<double>(), s[1].as<double>(), s[2].as<double>() * kDegToRad);
    }
    const YAML::Node list = root["goals"];
    if (!list || !list.IsSequence() || list.size() == 0) return source_name + ": goals: needs a non-empty list";
    goals.clear();
    for (std::size_t i = 0; i < list.size(); ++i) {
      const YAML::Node g = list[i];
      if (!g.IsSequence() || (g.size() != 2 && g.size() != 3))
        return source_name + ": goals." + std::to_string(i) + ": needs [x, y] or [x, y, yaw_deg]";
      goals.emplace_back(g[0].as<double>(), g[1].as<double>(), g.size() == 3 ? g[2].as<double>() * kDegToRad : 0.0);
    }
  } catch (const YAML::Exception& e) {
    return source_name + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
  }
  return {};
}

std::string loadGoalFile(const std::string& path, std::vector<Eigen::Vector3d>& goals,
                         Eigen::Vector3d* start) {
  std::string text;
  const std::string error = readFile(path, text);
  return error.empty() ? parseGoalYaml(text, path, goals, start) : error;
}

}  // namespace world
}  // namespace kiwi_controller

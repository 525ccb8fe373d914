// World, laser and goal-sequence files (yaml-cpp). ROS-free.
//
// World file:
//   world:
//     obstacles:
//       - {type: circle, name: table, center: [x, y], radius: r}
//       - {type: segment, from: [x, y], to: [x, y], thickness: 0.1}
//       - {type: polyline, points: [[x, y], [x, y], ...], closed: true, thickness: 0.1}
//     (thickness [m], default 0: an ideal line)
//       - {type: box, center: [x, y], size: [length_x, width_y], yaw_deg: 30}
//   laser: {fov_deg: 360, beam_count: 360, range_min: 0.05, range_max: 8.0,
//           noise_stddev: 0.005, seed: 1, mount: [x, y, yaw_deg]}
//   robot_radius: 0.40            # footprint circle for collisions [m]
// Goal file:
//   start: [x, y, yaw_deg]           (optional: where the robot starts, odom's origin in the world)
//   goals: [[x, y, yaw_deg], ...]   (in the world's frame, `map` in the ROS nodes)
#pragma once

#include "kiwi_controller/world/world.hpp"

#include <string>
#include <vector>

namespace kiwi_controller {
namespace world {

struct WorldFile {
  World world;
  LaserParams laser;
  double robot_radius_m = 0.40;
};

/// Empty string on success, else one line naming the file and the bad entry.
std::string loadWorldFile(const std::string& path, WorldFile& out);
std::string parseWorldYaml(const std::string& text, const std::string& source_name, WorldFile& out);

/// Goals (x [m], y [m], θ [rad]) from `goals: [[x, y, yaw_deg], ...]`.
/// `start` (optional) receives the start pose when the file has one; unchanged otherwise.
std::string loadGoalFile(const std::string& path, std::vector<Eigen::Vector3d>& goals,
                         Eigen::Vector3d* start = nullptr);
std::string parseGoalYaml(const std::string& text, const std::string& source_name,
                          std::vector<Eigen::Vector3d>& goals, Eigen::Vector3d* start = nullptr);

}  // namespace world
}  // namespace kiwi_controller

// An occupancy grid in the ROS map convention (nav_msgs/OccupancyGrid, map_server), ROS-free.
//
// Cell (cx, cy) covers [origin + cx·res, origin + (cx+1)·res) × [.. cy ..) in the grid's frame;
// row-major, row 0 = the lowest y. Values: 0 free … 100 occupied, -1 unknown (as the message).
// The origin is the pose (x [m], y [m], yaw [rad]) of cell (0, 0)'s outer corner in `map`.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace world {

struct OccupancyGrid {
  static constexpr std::int8_t kFree = 0;
  static constexpr std::int8_t kOccupied = 100;
  static constexpr std::int8_t kUnknown = -1;

  int width = 0;                  ///< cells along x
  int height = 0;                 ///< cells along y
  double resolution_m = 0.05;     ///< cell edge [m]
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< (x, y, yaw) of cell (0,0)'s corner in map
  std::vector<std::int8_t> cells; ///< width × height, row-major from the lowest row

  bool empty() const { return width <= 0 || height <= 0; }
  bool inBounds(int cx, int cy) const { return cx >= 0 && cy >= 0 && cx < width && cy < height; }
  std::int8_t at(int cx, int cy) const { return cells[static_cast<std::size_t>(cy) * width + cx]; }
  std::int8_t& at(int cx, int cy) { return cells[static_cast<std::size_t>(cy) * width + cx]; }

  /// A map-frame point in grid coordinates [cells] (continuous: cell (i, j) spans [i, i+1)).
  Eigen::Vector2d toGrid(const Eigen::Vector2d& p_map) const {
    const double c = std::cos(origin.z()), s = std::sin(origin.z());
    const Eigen::Vector2d d = p_map - origin.head<2>();
    return Eigen::Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y()) / resolution_m;
  }
  /// Grid coordinates [cells] → map frame [m].
  Eigen::Vector2d toMap(const Eigen::Vector2d& g) const {
    const double c = std::cos(origin.z()), s = std::sin(origin.z());
    const Eigen::Vector2d d = g * resolution_m;
    return origin.head<2>() + Eigen::Vector2d(c * d.x() - s * d.y(), s * d.x() + c * d.y());
  }
  /// Cell holding a map-frame point; false outside the grid.
  bool cellOf(const Eigen::Vector2d& p_map, int& cx, int& cy) const {
    const Eigen::Vector2d g = toGrid(p_map);
    cx = static_cast<int>(std::floor(g.x()));
    cy = static_cast<int>(std::floor(g.y()));
    return inBounds(cx, cy);
  }
  Eigen::Vector2d cellCenter(int cx, int cy) const { return toMap(Eigen::Vector2d(cx + 0.5, cy + 0.5)); }
};

}  // namespace world
}  // namespace kiwi_controller

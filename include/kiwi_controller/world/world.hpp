// A 2D world of obstacles (circles, segments, polylines, boxes, and optionally an occupancy
// grid) with exact ray casting, clearance and footprint collision, and a simulated laser.
// ROS-free (Eigen only).
//
// Frames: every obstacle is given in `odom` (the simulator's world frame) [m]; a pose is
// (x [m], y [m], θ [rad]) of base_link in odom. (The ROS nodes call this frame `map`.)
#pragma once

#include "kiwi_controller/world/occupancy_grid.hpp"

#include <Eigen/Core>

#include <memory>
#include <random>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace world {

struct Circle {
  Eigen::Vector2d center{0.0, 0.0};
  double radius_m = 0.0;
};

struct Segment {
  Eigen::Vector2d from{0.0, 0.0};
  Eigen::Vector2d to{0.0, 0.0};
};

/// A solid convex polygon (boxes become one): its edges block rays, and a point inside it
/// is inside the obstacle. Vertices counter-clockwise.
struct SolidPolygon {
  std::vector<Eigen::Vector2d> vertices;
};

/// What a YAML obstacle list describes, kept for display (markers) and reporting.
struct ShapeDescription {
  enum class Kind { kCircle, kSegment, kPolyline, kBox };
  Kind kind = Kind::kCircle;
  std::string name;
  std::vector<Eigen::Vector2d> points;  ///< circle: centre; segment/polyline: points; box: 4 corners
  double radius_m = 0.0;                ///< circle only
  bool closed = false;                  ///< polyline only
  double thickness_m = 0.0;             ///< segment/polyline: 0 = an ideal line
};

struct GridLayer;  // world.cpp: the grid and its column distance tables

class World {
 public:
  void addCircle(const Eigen::Vector2d& center, double radius_m, const std::string& name = "");
  /// A line of zero thickness, or with `thickness_m` > 0 a solid strip of that width around
  /// it, extended by half the thickness past each end (a real wall: a laser beam that
  /// meets an ideal line end-on passes it).
  void addSegment(const Eigen::Vector2d& from, const Eigen::Vector2d& to, const std::string& name = "",
                  double thickness_m = 0.0);
  /// Open or closed chain of segments (a closed chain is an outline, not a solid), each
  /// piece as addSegment.
  void addPolyline(const std::vector<Eigen::Vector2d>& points, bool closed, const std::string& name = "",
                   double thickness_m = 0.0);
  /// Solid box of full size (length_x, width_y) [m] centred at `center`, rotated by yaw.
  void addBox(const Eigen::Vector2d& center, const Eigen::Vector2d& size_m, double yaw_rad,
              const std::string& name = "");

  /// An occupancy grid as obstacles, in the same frame as the shapes (replaces an earlier
  /// grid). Solid are the cells with a value < 0 (unknown) or ≥ `solid_from` (100 =
  /// occupied; 1–99 appear only in scale-mode maps), and everything outside the grid: the
  /// robot cannot leave the known map, and a beam that reaches the map's edge stops there.
  /// Each cell is its full square. Precomputes per-column nearest-solid/free tables
  /// (O(cells), 16 bytes per cell); the grid is shared, not copied, between copies of World.
  /// An empty grid (or one whose cells do not match width × height) removes the grid.
  void setGrid(const OccupancyGrid& grid, int solid_from = 50);
  void clearGrid();
  /// The grid given to setGrid, or nullptr.
  const OccupancyGrid* grid() const;
  /// Whether the grid cell (cx, cy) is solid (outside the grid: true). False without a grid.
  bool gridCellSolid(int cx, int cy) const;

  /// Distance [m] from `origin` along the unit direction at `angle_rad` (odom) to the first
  /// obstacle surface, or +inf when nothing is hit within `max_range_m`. Exact (closed-form
  /// ray–segment and ray–circle intersections; on the grid the cell-by-cell traversal of
  /// Amanatides & Woo, exact to the cell boundary). A ray starting inside a circle, a solid
  /// polygon or a solid cell (or outside the grid) hits at 0.
  double castRay(const Eigen::Vector2d& origin, double angle_rad, double max_range_m) const;

  /// Signed distance [m] from `point` to the nearest obstacle surface: negative inside a
  /// circle, solid polygon or solid cell. +inf for an empty world. On the grid it is exact:
  /// the Euclidean distance to the nearest solid cell's square (or the grid's edge); inside
  /// a solid cell or outside the grid, minus the distance to the nearest free cell's square
  /// (−inf when no cell is free). Cost O(distance / resolution) on the grid.
  double clearance(const Eigen::Vector2d& point) const;

  /// The robot footprint (a circle of `radius_m` at `center`) touches or overlaps an obstacle.
  bool collides(const Eigen::Vector2d& center, double radius_m) const {
    return clearance(center) < radius_m;
  }

  const std::vector<Circle>& circles() const { return circles_; }
  const std::vector<Segment>& segments() const { return segments_; }
  const std::vector<SolidPolygon>& solids() const { return solids_; }
  const std::vector<ShapeDescription>& shapes() const { return shapes_; }
  bool empty() const { return circles_.empty() && segments_.empty() && solids_.empty() && !grid_; }

  /// Axis-aligned box [m] around every shape (circles with their radius, thick walls with
  /// their thickness) and the grid's area; false for an empty world.
  bool bounds(Eigen::Vector2d& min_xy, Eigen::Vector2d& max_xy) const;

 private:
  void addStrip(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double thickness_m);
  std::shared_ptr<const GridLayer> grid_;
  std::vector<Circle> circles_;
  std::vector<Segment> segments_;      ///< free segments (incl. polyline pieces)
  std::vector<SolidPolygon> solids_;   ///< boxes
  std::vector<ShapeDescription> shapes_;
};

/// Distance from `origin` along unit `direction` to the segment, or +inf (exact).
double raySegment(const Eigen::Vector2d& origin, const Eigen::Vector2d& direction, const Segment& s);
/// Distance from `origin` along unit `direction` to the circle's boundary (0 inside), or +inf.
double rayCircle(const Eigen::Vector2d& origin, const Eigen::Vector2d& direction, const Circle& c);
/// Distance from a point to a segment.
double pointSegmentDistance(const Eigen::Vector2d& p, const Segment& s);
/// Distance between two segments (0 when they cross or touch).
double segmentSegmentDistance(const Segment& a, const Segment& b);

/// The shapes of `world` as a grid (yaw 0, cells of `resolution_m` [m], 0 free / 100
/// occupied, no unknown cells): a cell is occupied when its square comes within `margin_m`
/// [m] of an obstacle (margin 0: touches or overlaps it; exact square–shape distances). The
/// grid covers world.bounds() plus the margin and one cell on each side; a world's grid
/// layer is not rasterised again (only its shapes). An empty world gives an empty grid.
void rasterize(const World& world, double resolution_m, double margin_m, OccupancyGrid& out);

/// Laser scanner model. Beams at angle_min + i·(angle_max − angle_min)/(beam_count − 1)
/// in the laser frame, which sits at `mount_xy_m`, `mount_yaw_rad` in base_link.
struct LaserParams {
  double angle_min_rad = -3.14159265358979;
  double angle_max_rad = 3.14159265358979 * (1.0 - 2.0 / 360.0);
  int beam_count = 360;
  double range_min_m = 0.05;
  double range_max_m = 8.0;
  double noise_stddev_m = 0.005;   ///< Gaussian range noise; 0 = exact
  unsigned int seed = 1;           ///< noise seed: same seed, same scans
  Eigen::Vector2d mount_xy_m{0.0, 0.0};
  double mount_yaw_rad = 0.0;

  double angleIncrement() const {
    return beam_count > 1 ? (angle_max_rad - angle_min_rad) / (beam_count - 1) : 0.0;
  }
  /// Empty when valid, else one line naming the field.
  std::string validate() const;
};

class LaserSimulator {
 public:
  explicit LaserSimulator(const LaserParams& params);
  /// Ranges [m] of one scan from the robot pose (x, y, θ) in odom. A beam that hits
  /// nothing within range_max returns +inf (REP-117); noise never takes a range below
  /// range_min or beyond range_max.
  void scan(const World& world, const Eigen::Vector3d& robot_pose, std::vector<float>& ranges);
  const LaserParams& params() const { return params_; }

 private:
  LaserParams params_;
  std::mt19937 rng_;
  std::normal_distribution<double> noise_;
};

/// Scan ranges → obstacle points in base_link [m] (finite, within [range_min, range_max]).
void scanToPoints(const LaserParams& laser, const std::vector<float>& ranges,
                  std::vector<Eigen::Vector2d>& points_base);

}  // namespace world
}  // namespace kiwi_controller

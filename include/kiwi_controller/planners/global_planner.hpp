// Global planner on an occupancy grid for a circular robot (ROS-free, Eigen only), and the
// path follower that turns its path into a carrot for the local planners.
//
// Own A*, not MRPT 2.5's mrpt::nav::PlannerSimple2D, which does not fit:
//  - it inflates by ceil(r/res) rounds of 8-neighbour dilation: a square, not the circular
//    footprint (over-inflates diagonally), and the outer two cells are never inflated;
//  - no cost beyond the robot radius: its wavefront path hugs the inflated boundary at zero
//    margin, the grazing the local planners then inherit;
//  - a start inside the inflation (a robot that grazed an obstacle) is walled in: no path;
//  - it rebuilds and re-inflates the whole grid on every call (allocation, O(r/res) sweeps),
//    and its wavefront re-sweeps a growing box; no temporary obstacles, no failure reason;
//  - the diagonal step costs 3/2 instead of √2, and it needs a COccupancyGridMap2D copy.
//
// Here: an exact Euclidean distance transform to the obstacle cells' squares (once per map),
// A* over the cell centres (8-connected, octile heuristic, edge cost = length ×
// (1 + cost_weight × inflation cost)), line-of-sight shortcutting that keeps clearance, and
// temporary obstacles (laser / obstacle memory) stamped into a scratch copy for replanning.
//
// Clearance guarantee: a cell is traversable iff the clearance of its centre (distance to the
// nearest obstacle square) is ≥ lethalClearance() = √(r² + 2·res²) (+1 µm). Between two adjacent
// centres (≤ res·√2 apart) that keeps every point ≥ r from every obstacle (for a convex
// obstacle the clearance inside a segment of length L with end clearances ≥ m is ≥ √(m² − L²)).
// Shortcuts and the start/goal connections are accepted only under a conservative (Lipschitz)
// bound or an exact segment-to-square distance, so the whole path, start to goal, stays ≥ robot_radius_m from the map's obstacles and the extra points — except the
// escape segment of a start that already was within the robot radius.
//
// Frames: inputs and outputs in the map frame (the grid's frame, origin may be rotated).
#pragma once

#include "kiwi_controller/world/occupancy_grid.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace kiwi_controller {
namespace planners {

struct GlobalPlannerParams {
  double robot_radius_m = 0.35;      ///< footprint circle: clearance below it is lethal
  double inflation_radius_m = 0.6;   ///< clearance where the inflation cost reaches 0 (> robot radius)
  /// Edge cost = length × (1 + cost_weight × c), c = ((R − d)/(R − r))² for clearance d in
  /// [r, R) (R = inflation radius), 0 beyond: the path keeps away from walls where it can.
  double cost_weight = 3.0;
  bool unknown_is_lethal = true;     ///< unknown cells (−1) and the outside of the map are obstacles
  int occupied_threshold = 65;       ///< a cell with a value ≥ this is an obstacle (0…100)
  /// Shortcuts keep clearance ≥ robot radius + this, or (where the grid path itself is
  /// tighter, e.g. in a door) ≥ the grid path's own clearance − one cell, never < the radius.
  double shortcut_margin_m = 0.10;
  /// A start within the robot radius (after a graze) escapes to the nearest traversable cell
  /// at most this far away [m].
  double max_start_escape_m = 0.5;
  double waypoint_spacing_m = 0.5;   ///< longer output segments are split evenly; 0 = no split
};

/// Empty when valid, else one line naming the field.
std::string validate(const GlobalPlannerParams& params);

struct GlobalPath {
  std::vector<Eigen::Vector2d> points;  ///< map frame [m]: start (exactly), …, goal (exactly)
  std::vector<double> cumulative_m;     ///< arc length from the start at each point [m]
  double length_m = 0.0;                ///< polyline length [m]
  double grid_length_m = 0.0;           ///< A* cell path (centre to centre) before shortcutting [m]
  double grid_cost = 0.0;               ///< its cost (same unit as length: m × (1 + w·c))
  /// Conservative lower bound of the clearance along the path (escape segment excluded) [m].
  double min_clearance_m = 0.0;
  bool start_escaped = false;           ///< the start was within the robot radius; points[1] is out
  int expanded_cells = 0;               ///< A* pops
  void clear();
};

class GlobalPlanner {
 public:
  explicit GlobalPlanner(const GlobalPlannerParams& params = GlobalPlannerParams());

  /// Builds the distance transform and preallocates the search buffers. Empty when the map is
  /// usable, else one line naming the field (the planner then has no map).
  std::string setMap(const world::OccupancyGrid& map);
  bool hasMap() const { return width_ > 0; }

  /// Plans start → goal (map frame). `extra_obstacles_map`: points (laser, obstacle memory)
  /// that count as obstacles for this call only. False with a one-line `reason` when there is
  /// no path (goal within the robot radius, outside the map, in unknown space, not connected).
  /// Not thread-safe: it writes the planner's search buffers (hence not const).
  bool plan(const Eigen::Vector2d& start_map, const Eigen::Vector2d& goal_map, GlobalPath& out,
            std::string* reason = nullptr, const std::vector<Eigen::Vector2d>* extra_obstacles_map = nullptr);

  /// Whether the path from segment `from_index` (points[from_index] → points[from_index+1]) on
  /// passes within `robot_radius_m` of one of the points. With `from_point_map` the first
  /// segment checked starts there instead (the robot's projection onto the path).
  static bool blocked(const GlobalPath& path, std::size_t from_index,
                      const std::vector<Eigen::Vector2d>& obstacles_map, double robot_radius_m,
                      const Eigen::Vector2d* from_point_map = nullptr);

  /// Exact distance [m] from a map point to the nearest obstacle square of the map (and to the
  /// extra points), capped at queryRange(); 0 inside an obstacle cell. Needs a map.
  double clearanceAt(const Eigen::Vector2d& p_map,
                     const std::vector<Eigen::Vector2d>* extra_obstacles_map = nullptr) const;
  /// Clearance values are exact up to this distance [m].
  double queryRange() const { return query_range_m_; }
  /// Exact clearance of a cell centre (static map) [m], capped at 1e6.
  double cellClearance(int cx, int cy) const { return clear_[static_cast<std::size_t>(cy) * width_ + cx]; }
  /// √(r² + 2·res²) + 1 µm: the centre clearance a traversable cell needs [m].
  double lethalClearance() const { return lethal_m_; }
  bool traversable(int cx, int cy) const { return cellClearance(cx, cy) >= lethal_m_; }
  /// Inflation cost in [0, 1] of a clearance (1 at the robot radius, 0 from inflation_radius_m).
  double inflationCost(double clearance_m) const;

  const world::OccupancyGrid& map() const { return map_; }
  const GlobalPlannerParams& params() const { return params_; }

 private:
  void stampObstacles(const std::vector<Eigen::Vector2d>& points_map);
  bool isObstacleCell(int cx, int cy) const;
  double pointClearanceGrid(const Eigen::Vector2d& g, const std::vector<Eigen::Vector2d>* extra_grid) const;
  /// Conservative (Lipschitz, sampled) lower bound of the clearance [m] along a segment in
  /// grid coordinates, on the work grid; returns early once below `stop_below_m`.
  double segmentBound(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double ca, double cb,
                      double stop_below_m) const;
  /// Exact distance [m] from a grid-coordinate segment to the obstacle squares and this call's
  /// extra points, capped at queryRange(); returns early once below `stop_below_m`.
  double segmentDistance(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double stop_below_m) const;
  /// Nearest traversable cell within `max_cells` of g whose straight segment from g keeps
  /// `min_clear_m` (exactly).
  bool attach(const Eigen::Vector2d& g, double max_cells, double min_clear_m, int& node);
  bool search(int start, int goal, int& expanded);

  GlobalPlannerParams params_;
  world::OccupancyGrid map_;
  int width_ = 0, height_ = 0;
  double res_ = 0.0, lethal_m_ = 0.0, query_range_m_ = 0.0;
  std::vector<std::uint8_t> obstacle_;   ///< per cell: occupied (or unknown, when lethal)
  std::vector<float> clear_;             ///< exact centre clearance, static map [m]
  std::vector<float> work_;              ///< clear_ with this call's extra points stamped in
  bool work_dirty_ = false;
  // Search buffers (sized by setMap).
  std::vector<double> g_;
  std::vector<std::int32_t> parent_;
  std::vector<std::uint32_t> open_gen_, closed_gen_;
  std::uint32_t gen_ = 0;
  std::vector<std::pair<double, std::int32_t>> heap_;
  std::vector<std::int32_t> cells_;
  std::vector<Eigen::Vector2d> grid_pts_, extra_grid_;
  std::vector<double> grid_clear_;
  std::vector<std::pair<double, std::int32_t>> candidates_;
};

struct PathFollowerParams {
  double lookahead_m = 1.0;      ///< carrot distance along the path ahead of the projection [m]
  /// The projection looks at most this far ahead of the current progress [m]: a path that
  /// comes back near itself does not make the progress jump.
  double search_ahead_m = 2.0;
};

std::string validate(const PathFollowerParams& params);

struct Carrot {
  Eigen::Vector2d point{0.0, 0.0};       ///< map frame [m]
  Eigen::Vector2d projection{0.0, 0.0};  ///< the robot's projection onto the path [m]
  std::size_t segment = 0;               ///< segment of the projection (points[i] → points[i+1])
  double progress_m = 0.0;               ///< arc length of the projection (never decreases)
  double remaining_m = 0.0;              ///< path length from the projection to the goal
  double cross_track_m = 0.0;            ///< robot's distance from the projection
  bool is_goal = false;                  ///< the carrot is the final goal
};

/// Carrot along a GlobalPath: monotone progress, projection onto the nearest segment ahead.
class PathFollower {
 public:
  explicit PathFollower(const PathFollowerParams& params = PathFollowerParams());
  /// Copies the path (no allocation once the buffers are big enough); progress restarts at 0.
  void setPath(const GlobalPath& path);
  bool hasPath() const { return points_.size() >= 2; }
  /// Advances the progress to the robot's projection (never back) and returns the carrot.
  Carrot update(const Eigen::Vector2d& robot_map);
  double progress_m() const { return progress_m_; }
  std::size_t segment() const { return segment_; }
  /// The path's point at arc length s (clamped to the path), searched from the current segment.
  Eigen::Vector2d pointAtArc(double s) const { return pointAt(s, segment_); }
  double length_m() const { return cumulative_.empty() ? 0.0 : cumulative_.back(); }
  const std::vector<Eigen::Vector2d>& points() const { return points_; }
  const PathFollowerParams& params() const { return params_; }

 private:
  Eigen::Vector2d pointAt(double s, std::size_t hint) const;
  PathFollowerParams params_;
  std::vector<Eigen::Vector2d> points_;
  std::vector<double> cumulative_;
  double progress_m_ = 0.0;
  std::size_t segment_ = 0;
};

}  // namespace planners
}  // namespace kiwi_controller

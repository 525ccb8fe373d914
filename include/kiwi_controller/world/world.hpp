// A 2D world of obstacles (circles, segments, polylines, boxes) with exact ray casting,
// clearance and footprint collision, and a simulated laser. ROS-free (Eigen only).
//
// Frames: every obstacle is given in `odom` (the simulator's world frame) [m]; a pose is
// (x [m], y [m], θ [rad]) of base_link in odom.
#pragma once

#include <Eigen/Core>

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

  /// Distance [m] from `origin` along the unit direction at `angle_rad` (odom) to the first
  /// obstacle surface, or +inf when nothing is hit within `max_range_m`. Exact (closed-form
  /// ray–segment and ray–circle intersections). A ray starting inside a circle or a solid
  /// polygon hits at 0.
  double castRay(const Eigen::Vector2d& origin, double angle_rad, double max_range_m) const;

  /// Signed distance [m] from `point` to the nearest obstacle surface: negative inside a
  /// circle or solid polygon. +inf for an empty world.
  double clearance(const Eigen::Vector2d& point) const;

  /// The robot footprint (a circle of `radius_m` at `center`) touches or overlaps an obstacle.
  bool collides(const Eigen::Vector2d& center, double radius_m) const {
    return clearance(center) < radius_m;
  }

  const std::vector<Circle>& circles() const { return circles_; }
  const std::vector<Segment>& segments() const { return segments_; }
  const std::vector<SolidPolygon>& solids() const { return solids_; }
  const std::vector<ShapeDescription>& shapes() const { return shapes_; }
  bool empty() const { return circles_.empty() && segments_.empty() && solids_.empty(); }

 private:
  void addStrip(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double thickness_m);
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

#include "kiwi_controller/world/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace kiwi_controller {
namespace world {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

bool insidePolygon(const SolidPolygon& poly, const Eigen::Vector2d& p) {
  // Convex, counter-clockwise: inside when left of (or on) every edge.
  const std::size_t n = poly.vertices.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = poly.vertices[i];
    const Eigen::Vector2d& b = poly.vertices[(i + 1) % n];
    if (cross(b - a, p - a) < 0.0) return false;
  }
  return n >= 3;
}

}  // namespace

double raySegment(const Eigen::Vector2d& origin, const Eigen::Vector2d& direction, const Segment& s) {
  // origin + t d = s.from + u (s.to − s.from), t ≥ 0, u ∈ [0, 1].
  const Eigen::Vector2d e = s.to - s.from;
  const double denom = cross(direction, e);
  const Eigen::Vector2d w = s.from - origin;
  const double length = e.norm();
  if (std::abs(denom) <= 1e-12 * length) {
    // Parallel (to rounding): only a collinear overlap hits, at the nearest end ahead.
    if (std::abs(cross(w, direction)) > 1e-12 * (1.0 + w.norm())) return kInf;
    const double t0 = w.dot(direction);
    const double t1 = (s.to - origin).dot(direction);
    if (t0 >= 0.0 && t1 >= 0.0) return std::min(t0, t1);
    if (t0 < 0.0 && t1 < 0.0) return kInf;
    return 0.0;  // the origin lies on the segment
  }
  const double t = cross(w, e) / denom;
  const double u = cross(w, direction) / denom;
  if (t < 0.0 || u < 0.0 || u > 1.0) return kInf;
  return t;
}

double rayCircle(const Eigen::Vector2d& origin, const Eigen::Vector2d& direction, const Circle& c) {
  // |origin + t d − c|² = r², d unit: t² + 2 b t + q = 0.
  const Eigen::Vector2d m = origin - c.center;
  const double q = m.squaredNorm() - c.radius_m * c.radius_m;
  if (q <= 0.0) return 0.0;  // starts inside: the solid is hit at once
  const double b = m.dot(direction);
  if (b >= 0.0) return kInf;  // pointing away
  const double disc = b * b - q;
  if (disc < 0.0) return kInf;
  // The nearer root, written to avoid cancellation: t = q / (−b + √disc).
  return q / (-b + std::sqrt(disc));
}

double pointSegmentDistance(const Eigen::Vector2d& p, const Segment& s) {
  const Eigen::Vector2d e = s.to - s.from;
  const double len2 = e.squaredNorm();
  double u = len2 > 0.0 ? (p - s.from).dot(e) / len2 : 0.0;
  u = std::clamp(u, 0.0, 1.0);
  return (s.from + u * e - p).norm();
}

void World::addCircle(const Eigen::Vector2d& center, double radius_m, const std::string& name) {
  circles_.push_back(Circle{center, radius_m});
  ShapeDescription d;
  d.kind = ShapeDescription::Kind::kCircle;
  d.name = name;
  d.points = {center};
  d.radius_m = radius_m;
  shapes_.push_back(d);
}

void World::addStrip(const Eigen::Vector2d& from, const Eigen::Vector2d& to, double thickness_m) {
  if (!(thickness_m > 0.0)) {
    segments_.push_back(Segment{from, to});
    return;
  }
  const Eigen::Vector2d d = to - from;
  const double len = d.norm();
  const Eigen::Vector2d u = len > 0.0 ? Eigen::Vector2d(d / len) : Eigen::Vector2d(1.0, 0.0);
  const Eigen::Vector2d n(-u.y(), u.x());
  const double h = 0.5 * thickness_m;
  SolidPolygon poly;  // counter-clockwise: along +u on the −n side, back on the +n side
  poly.vertices = {from - h * u - h * n, to + h * u - h * n, to + h * u + h * n, from - h * u + h * n};
  solids_.push_back(std::move(poly));
}

void World::addSegment(const Eigen::Vector2d& from, const Eigen::Vector2d& to, const std::string& name,
                       double thickness_m) {
  addStrip(from, to, thickness_m);
  ShapeDescription d;
  d.kind = ShapeDescription::Kind::kSegment;
  d.name = name;
  d.points = {from, to};
  d.thickness_m = thickness_m;
  shapes_.push_back(d);
}

void World::addPolyline(const std::vector<Eigen::Vector2d>& points, bool closed, const std::string& name,
                        double thickness_m) {
  for (std::size_t i = 0; i + 1 < points.size(); ++i) addStrip(points[i], points[i + 1], thickness_m);
  if (closed && points.size() > 2) addStrip(points.back(), points.front(), thickness_m);
  ShapeDescription d;
  d.kind = ShapeDescription::Kind::kPolyline;
  d.name = name;
  d.points = points;
  d.closed = closed;
  d.thickness_m = thickness_m;
  shapes_.push_back(d);
}

void World::addBox(const Eigen::Vector2d& center, const Eigen::Vector2d& size_m, double yaw_rad,
                   const std::string& name) {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  const double hx = 0.5 * size_m.x(), hy = 0.5 * size_m.y();
  SolidPolygon poly;
  const double corners[4][2] = {{hx, -hy}, {hx, hy}, {-hx, hy}, {-hx, -hy}};  // counter-clockwise
  for (const auto& k : corners)
    poly.vertices.push_back(center + Eigen::Vector2d(c * k[0] - s * k[1], s * k[0] + c * k[1]));
  ShapeDescription d;
  d.kind = ShapeDescription::Kind::kBox;
  d.name = name;
  d.points = poly.vertices;
  shapes_.push_back(d);
  solids_.push_back(std::move(poly));
}

double World::castRay(const Eigen::Vector2d& origin, double angle_rad, double max_range_m) const {
  const Eigen::Vector2d dir(std::cos(angle_rad), std::sin(angle_rad));
  double best = kInf;
  for (const Circle& c : circles_) best = std::min(best, rayCircle(origin, dir, c));
  for (const Segment& s : segments_) best = std::min(best, raySegment(origin, dir, s));
  for (const SolidPolygon& poly : solids_) {
    if (insidePolygon(poly, origin)) return 0.0;
    const std::size_t n = poly.vertices.size();
    for (std::size_t i = 0; i < n; ++i)
      best = std::min(best, raySegment(origin, dir, Segment{poly.vertices[i], poly.vertices[(i + 1) % n]}));
  }
  return best <= max_range_m ? best : kInf;
}

double World::clearance(const Eigen::Vector2d& point) const {
  double best = kInf;
  for (const Circle& c : circles_) best = std::min(best, (point - c.center).norm() - c.radius_m);
  for (const Segment& s : segments_) best = std::min(best, pointSegmentDistance(point, s));
  for (const SolidPolygon& poly : solids_) {
    double edge = kInf;
    const std::size_t n = poly.vertices.size();
    for (std::size_t i = 0; i < n; ++i)
      edge = std::min(edge, pointSegmentDistance(point, Segment{poly.vertices[i], poly.vertices[(i + 1) % n]}));
    best = std::min(best, insidePolygon(poly, point) ? -edge : edge);
  }
  return best;
}

std::string LaserParams::validate() const {
  std::ostringstream out;
  if (beam_count < 2) out << "laser.beam_count: must be >= 2 (got " << beam_count << ")";
  else if (!(angle_max_rad > angle_min_rad)) out << "laser.angle_max: must exceed angle_min";
  else if (angle_max_rad - angle_min_rad > 2.0 * 3.14159265358979 + 1e-9) out << "laser: field of view above 360 deg";
  else if (!(range_min_m >= 0.0)) out << "laser.range_min: must be >= 0 (got " << range_min_m << ")";
  else if (!(range_max_m > range_min_m)) out << "laser.range_max: must exceed range_min (got " << range_max_m << ")";
  else if (!(noise_stddev_m >= 0.0)) out << "laser.noise_stddev: must be >= 0 (got " << noise_stddev_m << ")";
  return out.str();
}

LaserSimulator::LaserSimulator(const LaserParams& params)
    : params_(params), rng_(params.seed), noise_(0.0, params.noise_stddev_m > 0.0 ? params.noise_stddev_m : 1.0) {}

void LaserSimulator::scan(const World& world, const Eigen::Vector3d& robot_pose, std::vector<float>& ranges) {
  const double c = std::cos(robot_pose.z()), s = std::sin(robot_pose.z());
  const Eigen::Vector2d origin =
      robot_pose.head<2>() + Eigen::Vector2d(c * params_.mount_xy_m.x() - s * params_.mount_xy_m.y(),
                                             s * params_.mount_xy_m.x() + c * params_.mount_xy_m.y());
  const double base_angle = robot_pose.z() + params_.mount_yaw_rad;
  const double step = params_.angleIncrement();
  ranges.resize(params_.beam_count);
  for (int i = 0; i < params_.beam_count; ++i) {
    double r = world.castRay(origin, base_angle + params_.angle_min_rad + i * step, params_.range_max_m);
    if (std::isfinite(r) && params_.noise_stddev_m > 0.0)
      r = std::clamp(r + noise_(rng_), params_.range_min_m, params_.range_max_m);
    ranges[i] = static_cast<float>(r);
  }
}

void scanToPoints(const LaserParams& laser, const std::vector<float>& ranges,
                  std::vector<Eigen::Vector2d>& points_base) {
  points_base.clear();
  const double c = std::cos(laser.mount_yaw_rad), s = std::sin(laser.mount_yaw_rad);
  const double step = laser.angleIncrement();
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const double r = ranges[i];
    if (!std::isfinite(r) || r < laser.range_min_m || r > laser.range_max_m) continue;
    const double a = laser.angle_min_rad + static_cast<double>(i) * step;
    const Eigen::Vector2d p_laser(r * std::cos(a), r * std::sin(a));
    points_base.push_back(laser.mount_xy_m + Eigen::Vector2d(c * p_laser.x() - s * p_laser.y(),
                                                             s * p_laser.x() + c * p_laser.y()));
  }
}

}  // namespace world
}  // namespace kiwi_controller

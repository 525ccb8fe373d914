#include "kiwi_controller/world/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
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

// The grid as obstacles. For each column i and row r, the nearest solid (and free) row at or
// below r and at or above r: the first pass of a separable distance transform. A clearance
// query finishes the second pass at the query point itself, column by column outwards, and
// stops when the columns' x distance alone exceeds the best found: exact, O(answer / res).
struct GridLayer {
  OccupancyGrid grid;
  std::vector<std::uint8_t> solid;          // width × height, row-major like grid.cells
  std::vector<std::int32_t> solid_below, solid_above, free_below, free_above;  // column-major
  bool any_free = false;

  bool solidAt(int cx, int cy) const {
    return !grid.inBounds(cx, cy) || solid[static_cast<std::size_t>(cy) * grid.width + cx] != 0;
  }

  // Distance [cells] from grid point g to the nearest square of the marked kind (solid or
  // free cells, the outside not included), or `best` when none is nearer.
  double nearestSquare(const Eigen::Vector2d& g, bool want_solid, double best) const {
    const int w = grid.width, h = grid.height;
    const int r = std::clamp(static_cast<int>(std::floor(g.y())), 0, h - 1);
    const std::vector<std::int32_t>& below = want_solid ? solid_below : free_below;
    const std::vector<std::int32_t>& above = want_solid ? solid_above : free_above;
    auto axisGap = [](double v, int cell) { return std::max({cell - v, 0.0, v - (cell + 1)}); };
    auto column = [&](int i, double dx) {
      const std::size_t k = static_cast<std::size_t>(i) * h + r;
      double dy = kInf;
      if (below[k] >= 0) dy = axisGap(g.y(), below[k]);
      if (above[k] < h) dy = std::min(dy, axisGap(g.y(), above[k]));
      if (dy < kInf) best = std::min(best, std::hypot(dx, dy));
    };
    // Column c is the nearest to g; the x gap only grows from it outwards on either side.
    const int c = std::clamp(static_cast<int>(std::floor(g.x())), 0, w - 1);
    for (int k = 0;; ++k) {
      const int left = c - k, right = c + k;
      const bool left_live = left >= 0 && axisGap(g.x(), left) < best;
      if (left_live) column(left, axisGap(g.x(), left));
      const bool right_live = right < w && axisGap(g.x(), right) < best;
      if (right_live && k > 0) column(right, axisGap(g.x(), right));
      if (!left_live && !right_live) break;
    }
    return best;
  }
};

namespace {

// Amanatides & Woo: visit the cells the ray crosses, in order, to the first solid one (or
// the grid's edge). t is in cells along the unit direction; every boundary crossing is
// computed afresh from the start point (no accumulated steps).
double gridCastRay(const GridLayer& layer, const Eigen::Vector2d& origin, double angle_rad, double max_range_m) {
  const OccupancyGrid& g = layer.grid;
  const Eigen::Vector2d p = g.toGrid(origin);
  int ix = static_cast<int>(std::floor(p.x())), iy = static_cast<int>(std::floor(p.y()));
  if (layer.solidAt(ix, iy)) return 0.0;
  const double a = angle_rad - g.origin.z();
  const double dx = std::cos(a), dy = std::sin(a);
  const int step_x = dx > 0.0 ? 1 : -1, step_y = dy > 0.0 ? 1 : -1;
  const double t_max = max_range_m / g.resolution_m;
  for (;;) {
    const double tx = dx != 0.0 ? ((dx > 0.0 ? ix + 1 : ix) - p.x()) / dx : kInf;
    const double ty = dy != 0.0 ? ((dy > 0.0 ? iy + 1 : iy) - p.y()) / dy : kInf;
    const double t = std::min(tx, ty);
    if (!(t <= t_max)) return kInf;
    if (tx <= ty) ix += step_x; else iy += step_y;
    if (layer.solidAt(ix, iy)) return std::max(t, 0.0) * g.resolution_m;
  }
}

double gridClearance(const GridLayer& layer, const Eigen::Vector2d& point) {
  const OccupancyGrid& g = layer.grid;
  const Eigen::Vector2d p = g.toGrid(point);
  const int ix = static_cast<int>(std::floor(p.x())), iy = static_cast<int>(std::floor(p.y()));
  if (!layer.solidAt(ix, iy)) {
    const double edge = std::min({p.x(), g.width - p.x(), p.y(), g.height - p.y()});
    return layer.nearestSquare(p, true, edge) * g.resolution_m;
  }
  if (!layer.any_free) return -kInf;
  return -layer.nearestSquare(p, false, kInf) * g.resolution_m;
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

double segmentSegmentDistance(const Segment& a, const Segment& b) {
  const Eigen::Vector2d ea = a.to - a.from, eb = b.to - b.from;
  const double o1 = cross(ea, b.from - a.from), o2 = cross(ea, b.to - a.from);
  const double o3 = cross(eb, a.from - b.from), o4 = cross(eb, a.to - b.from);
  if (((o1 < 0.0 && o2 > 0.0) || (o1 > 0.0 && o2 < 0.0)) && ((o3 < 0.0 && o4 > 0.0) || (o3 > 0.0 && o4 < 0.0)))
    return 0.0;  // a proper crossing; touching and collinear cases give 0 below
  return std::min({pointSegmentDistance(a.from, b), pointSegmentDistance(a.to, b), pointSegmentDistance(b.from, a),
                   pointSegmentDistance(b.to, a)});
}

namespace {

// Distances from an axis-aligned square [lo, hi] (closed) to the shapes.
struct Square {
  Eigen::Vector2d lo, hi;
  Eigen::Vector2d corner(int k) const {  // counter-clockwise from lo
    return Eigen::Vector2d(k == 1 || k == 2 ? hi.x() : lo.x(), k >= 2 ? hi.y() : lo.y());
  }
  double distance(const Eigen::Vector2d& p) const {
    return (p.cwiseMax(lo).cwiseMin(hi) - p).norm();
  }
  double distance(const Segment& s) const {
    if (distance(s.from) == 0.0 || distance(s.to) == 0.0) return 0.0;
    double d = kInf;
    for (int k = 0; k < 4; ++k) d = std::min(d, segmentSegmentDistance(s, Segment{corner(k), corner((k + 1) % 4)}));
    return d;
  }
  double distance(const SolidPolygon& poly) const {
    if (insidePolygon(poly, 0.5 * (lo + hi))) return 0.0;
    if (!poly.vertices.empty() && distance(poly.vertices.front()) == 0.0) return 0.0;
    double d = kInf;
    const std::size_t n = poly.vertices.size();
    for (std::size_t i = 0; i < n; ++i) d = std::min(d, distance(Segment{poly.vertices[i], poly.vertices[(i + 1) % n]}));
    return d;
  }
  double distance(const Circle& c) const { return std::max(distance(c.center) - c.radius_m, 0.0); }
};

}  // namespace

void rasterize(const World& world, double resolution_m, double margin_m, OccupancyGrid& out) {
  out = OccupancyGrid{};
  out.resolution_m = resolution_m;
  if (!(resolution_m > 0.0)) return;
  const double margin = std::max(margin_m, 0.0);
  // Solids must overlap a cell by more than kContact (contact along its edge does not
  // occupy it: a wall face on a grid line stays in its own cells); an ideal line occupies
  // every cell it touches (it has no inside of its own), within kContact.
  constexpr double kContact = 1e-9;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(kInf), hi = Eigen::Vector2d::Constant(-kInf);
  auto grow = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { lo = lo.cwiseMin(a); hi = hi.cwiseMax(b); };
  for (const Circle& c : world.circles())
    grow(c.center - Eigen::Vector2d::Constant(c.radius_m), c.center + Eigen::Vector2d::Constant(c.radius_m));
  for (const Segment& s : world.segments()) grow(s.from.cwiseMin(s.to), s.from.cwiseMax(s.to));
  for (const SolidPolygon& poly : world.solids())
    for (const Eigen::Vector2d& v : poly.vertices) grow(v, v);
  if (!(lo.x() <= hi.x())) return;
  const int x0 = static_cast<int>(std::floor((lo.x() - margin) / resolution_m)) - 1;
  const int y0 = static_cast<int>(std::floor((lo.y() - margin) / resolution_m)) - 1;
  const int x1 = static_cast<int>(std::ceil((hi.x() + margin) / resolution_m)) + 1;
  const int y1 = static_cast<int>(std::ceil((hi.y() + margin) / resolution_m)) + 1;
  out.width = x1 - x0;
  out.height = y1 - y0;
  out.origin = Eigen::Vector3d(x0 * resolution_m, y0 * resolution_m, 0.0);
  out.cells.assign(static_cast<std::size_t>(out.width) * out.height, OccupancyGrid::kFree);

  // Each shape visits only the cells of its own box grown by the margin.
  auto visit = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b, double shrink, auto&& dist) {
    const int i0 = std::max(0, static_cast<int>(std::floor((a.x() - margin) / resolution_m)) - x0 - 1);
    const int j0 = std::max(0, static_cast<int>(std::floor((a.y() - margin) / resolution_m)) - y0 - 1);
    const int i1 = std::min(out.width - 1, static_cast<int>(std::ceil((b.x() + margin) / resolution_m)) - x0);
    const int j1 = std::min(out.height - 1, static_cast<int>(std::ceil((b.y() + margin) / resolution_m)) - y0);
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        std::int8_t& cell = out.at(i, j);
        if (cell == OccupancyGrid::kOccupied) continue;
        Square sq;
        sq.lo = Eigen::Vector2d((x0 + i) * resolution_m + shrink, (y0 + j) * resolution_m + shrink);
        sq.hi = Eigen::Vector2d((x0 + i + 1) * resolution_m - shrink, (y0 + j + 1) * resolution_m - shrink);
        if (dist(sq) <= margin) cell = OccupancyGrid::kOccupied;
      }
    }
  };
  for (const Circle& c : world.circles())
    visit(c.center - Eigen::Vector2d::Constant(c.radius_m), c.center + Eigen::Vector2d::Constant(c.radius_m),
          kContact, [&](const Square& sq) { return sq.distance(c); });
  for (const Segment& s : world.segments())
    visit(s.from.cwiseMin(s.to), s.from.cwiseMax(s.to), -kContact, [&](const Square& sq) { return sq.distance(s); });
  for (const SolidPolygon& poly : world.solids()) {
    Eigen::Vector2d a = Eigen::Vector2d::Constant(kInf), b = Eigen::Vector2d::Constant(-kInf);
    for (const Eigen::Vector2d& v : poly.vertices) { a = a.cwiseMin(v); b = b.cwiseMax(v); }
    visit(a, b, kContact, [&](const Square& sq) { return sq.distance(poly); });
  }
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
  if (grid_) best = std::min(best, gridCastRay(*grid_, origin, angle_rad, std::min(best, max_range_m)));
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
  if (grid_) best = std::min(best, gridClearance(*grid_, point));
  return best;
}

void World::setGrid(const OccupancyGrid& grid, int solid_from) {
  auto layer = std::make_shared<GridLayer>();
  layer->grid = grid;
  const int w = grid.width, h = grid.height;
  if (grid.empty() || grid.cells.size() != static_cast<std::size_t>(w) * h || !(grid.resolution_m > 0.0)) {
    grid_.reset();  // nothing known: no grid (an empty map would otherwise make all solid)
    return;
  }
  layer->solid.resize(grid.cells.size());
  for (std::size_t k = 0; k < grid.cells.size(); ++k) {
    const int v = grid.cells[k];
    layer->solid[k] = (v < 0 || v >= solid_from) ? 1 : 0;
    layer->any_free = layer->any_free || layer->solid[k] == 0;
  }
  const std::size_t n = grid.cells.size();
  layer->solid_below.assign(n, -1);
  layer->free_below.assign(n, -1);
  layer->solid_above.assign(n, h);
  layer->free_above.assign(n, h);
  for (int i = 0; i < w; ++i) {
    const std::size_t col = static_cast<std::size_t>(i) * h;
    int last_solid = -1, last_free = -1;
    for (int r = 0; r < h; ++r) {
      if (layer->solid[static_cast<std::size_t>(r) * w + i]) last_solid = r; else last_free = r;
      layer->solid_below[col + r] = last_solid;
      layer->free_below[col + r] = last_free;
    }
    int next_solid = h, next_free = h;
    for (int r = h - 1; r >= 0; --r) {
      if (layer->solid[static_cast<std::size_t>(r) * w + i]) next_solid = r; else next_free = r;
      layer->solid_above[col + r] = next_solid;
      layer->free_above[col + r] = next_free;
    }
  }
  grid_ = std::move(layer);
}

void World::clearGrid() { grid_.reset(); }

const OccupancyGrid* World::grid() const { return grid_ ? &grid_->grid : nullptr; }

bool World::gridCellSolid(int cx, int cy) const { return grid_ && grid_->solidAt(cx, cy); }

bool World::bounds(Eigen::Vector2d& min_xy, Eigen::Vector2d& max_xy) const {
  min_xy = Eigen::Vector2d::Constant(kInf);
  max_xy = Eigen::Vector2d::Constant(-kInf);
  auto add = [&](const Eigen::Vector2d& p) {
    min_xy = min_xy.cwiseMin(p);
    max_xy = max_xy.cwiseMax(p);
  };
  for (const Circle& c : circles_) {
    add(c.center - Eigen::Vector2d::Constant(c.radius_m));
    add(c.center + Eigen::Vector2d::Constant(c.radius_m));
  }
  for (const Segment& s : segments_) { add(s.from); add(s.to); }
  for (const SolidPolygon& poly : solids_)
    for (const Eigen::Vector2d& v : poly.vertices) add(v);
  if (grid_) {
    const OccupancyGrid& g = grid_->grid;
    add(g.toMap({0.0, 0.0}));
    add(g.toMap({double(g.width), 0.0}));
    add(g.toMap({0.0, double(g.height)}));
    add(g.toMap({double(g.width), double(g.height)}));
  }
  return min_xy.x() <= max_xy.x();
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

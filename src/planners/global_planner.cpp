#include "kiwi_controller/planners/global_planner.hpp"

#include "kiwi_controller/common/field_check.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace kiwi_controller {
namespace planners {

namespace {

constexpr double kSqrt2 = 1.41421356237309504880;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEdtInf = 1e20;   // "no obstacle" in the squared-distance transform
constexpr float kFarClearance = 1e6f;

/// Felzenszwalb–Huttenlocher 1D squared distance transform: d[q] = min_p (q − p)² + f[p]
/// over the finite entries of f (kEdtInf = none). v, z: scratch of n and n + 1.
void edt1d(const double* f, int n, double* d, int* v, double* z) {
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (f[q] >= kEdtInf) continue;
    double s = -kInf;
    while (k >= 0) {
      const int p = v[k];
      s = ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p));
      if (s > z[k]) break;
      --k;
    }
    if (k < 0) s = -kInf;
    ++k;
    v[k] = q;
    z[k] = s;
  }
  if (k < 0) {
    for (int q = 0; q < n; ++q) d[q] = kEdtInf;
    return;
  }
  z[k + 1] = kInf;
  int j = 0;
  for (int q = 0; q < n; ++q) {
    while (z[j + 1] < q) ++j;
    const double dq = q - v[j];
    d[q] = dq * dq + f[v[j]];
  }
}

double pointBoxDistance(const Eigen::Vector2d& p, double x0, double y0, double x1, double y1) {
  const double dx = std::max({x0 - p.x(), 0.0, p.x() - x1});
  const double dy = std::max({y0 - p.y(), 0.0, p.y() - y1});
  return std::sqrt(dx * dx + dy * dy);
}

double pointSegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

/// The segment meets the box (Liang–Barsky clip).
bool segmentHitsBox(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double x0, double y0, double x1,
                    double y1) {
  double t0 = 0.0, t1 = 1.0;
  const Eigen::Vector2d d = b - a;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a.x() - x0, x1 - a.x(), a.y() - y0, y1 - a.y()};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0.0) t0 = std::max(t0, r);
    else t1 = std::min(t1, r);
    if (t0 > t1) return false;
  }
  return true;
}

/// Exact distance between a segment and an axis-aligned box (0 when they meet): for two
/// disjoint convex polygons the minimum is attained at a vertex of one of them.
double segmentBoxDistance(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double x0, double y0, double x1,
                          double y1) {
  if (segmentHitsBox(a, b, x0, y0, x1, y1)) return 0.0;
  double d = std::min(pointBoxDistance(a, x0, y0, x1, y1), pointBoxDistance(b, x0, y0, x1, y1));
  d = std::min(d, pointSegmentDistance(Eigen::Vector2d(x0, y0), a, b));
  d = std::min(d, pointSegmentDistance(Eigen::Vector2d(x1, y0), a, b));
  d = std::min(d, pointSegmentDistance(Eigen::Vector2d(x0, y1), a, b));
  d = std::min(d, pointSegmentDistance(Eigen::Vector2d(x1, y1), a, b));
  return d;
}

}  // namespace

std::string validate(const GlobalPlannerParams& p) {
  if (!(p.inflation_radius_m > p.robot_radius_m && std::isfinite(p.inflation_radius_m)) && p.robot_radius_m > 0.0) {
    std::ostringstream out;
    out << "global_planner/inflation_radius_m: must exceed robot_radius_m (got " << p.inflation_radius_m << ")";
    return out.str();
  }
  return checkFields("global_planner/", {positive("robot_radius_m", p.robot_radius_m),
      nonNegative("cost_weight", p.cost_weight), inRange("occupied_threshold", p.occupied_threshold, 1, 100),
      nonNegative("shortcut_margin_m", p.shortcut_margin_m), nonNegative("max_start_escape_m", p.max_start_escape_m),
      nonNegative("waypoint_spacing_m", p.waypoint_spacing_m, ", 0 = no split")});
}

void GlobalPath::clear() {
  points.clear();
  cumulative_m.clear();
  length_m = grid_length_m = grid_cost = min_clearance_m = 0.0;
  start_escaped = false;
  expanded_cells = 0;
}

GlobalPlanner::GlobalPlanner(const GlobalPlannerParams& params) : params_(params) {}

double GlobalPlanner::inflationCost(double d) const {
  const double r = params_.robot_radius_m, big_r = params_.inflation_radius_m;
  if (d >= big_r) return 0.0;
  if (d <= r) return 1.0;
  const double x = (big_r - d) / (big_r - r);
  return x * x;
}

std::string GlobalPlanner::setMap(const world::OccupancyGrid& map) {
  width_ = height_ = 0;
  std::ostringstream err;
  if (map.width <= 0 || map.height <= 0)
    err << "map.width, map.height: must be > 0 (got " << map.width << " x " << map.height << ")";
  else if (static_cast<long long>(map.width) * map.height > (1LL << 28))
    err << "map.width, map.height: " << map.width << " x " << map.height << " cells is too large";
  else if (map.cells.size() != static_cast<std::size_t>(map.width) * map.height)
    err << "map.cells: " << map.cells.size() << " values for " << map.width << " x " << map.height << " cells";
  else if (!(map.resolution_m > 0.0 && std::isfinite(map.resolution_m)))
    err << "map.resolution_m: must be > 0 (got " << map.resolution_m << ")";
  else if (!map.origin.allFinite())
    err << "map.origin: must be finite";
  if (!err.str().empty()) return err.str();

  map_ = map;
  const int w = map.width, h = map.height;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  res_ = map.resolution_m;
  const double r = params_.robot_radius_m;
  lethal_m_ = std::sqrt(r * r + 2.0 * res_ * res_) + 1e-6;  // + 1 µm: clearances are stored as float
  query_range_m_ = std::max(params_.inflation_radius_m, r + params_.shortcut_margin_m) + 2.0 * res_;

  obstacle_.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const int v = map.cells[i];
    obstacle_[i] = (v >= params_.occupied_threshold || (v < 0 && params_.unknown_is_lethal)) ? 1 : 0;
  }

  // Exact distance from each cell centre to the nearest obstacle square: the nearest point of
  // a square seen from another cell's centre is one of its corners or edge midpoints (or the
  // centre itself), all on the half-cell lattice; so mark those lattice points and run the
  // squared EDT there. One ring of padding cells stands for the outside of the map.
  const int lw = 2 * (w + 2) + 1, lh = 2 * (h + 2) + 1;
  std::vector<double> f(static_cast<std::size_t>(lw) * lh, kEdtInf);
  auto mark = [&](int px, int py) {  // padded cell coordinates
    for (int dv = 0; dv <= 2; ++dv)
      for (int du = 0; du <= 2; ++du) f[static_cast<std::size_t>(2 * py + dv) * lw + (2 * px + du)] = 0.0;
  };
  for (int py = 0; py < h + 2; ++py)
    for (int px = 0; px < w + 2; ++px) {
      const bool inside = px >= 1 && py >= 1 && px <= w && py <= h;
      if (inside ? obstacle_[static_cast<std::size_t>(py - 1) * w + (px - 1)] != 0 : params_.unknown_is_lethal)
        mark(px, py);
    }
  const int lmax = std::max(lw, lh);
  std::vector<double> col(lmax), out(lmax), z(lmax + 1);
  std::vector<int> v(lmax);
  for (int u = 0; u < lw; ++u) {
    for (int k = 0; k < lh; ++k) col[k] = f[static_cast<std::size_t>(k) * lw + u];
    edt1d(col.data(), lh, out.data(), v.data(), z.data());
    for (int k = 0; k < lh; ++k) f[static_cast<std::size_t>(k) * lw + u] = out[k];
  }
  for (int k = 0; k < lh; ++k) {
    double* row = &f[static_cast<std::size_t>(k) * lw];
    edt1d(row, lw, out.data(), v.data(), z.data());
    std::copy(out.begin(), out.begin() + lw, row);
  }
  clear_.resize(n);
  for (int cy = 0; cy < h; ++cy)
    for (int cx = 0; cx < w; ++cx) {
      const double d2 = f[static_cast<std::size_t>(2 * cy + 3) * lw + (2 * cx + 3)];
      clear_[static_cast<std::size_t>(cy) * w + cx] =
          d2 >= kEdtInf * 0.5 ? kFarClearance : static_cast<float>(std::sqrt(d2) * 0.5 * res_);
    }
  work_ = clear_;
  work_dirty_ = false;

  g_.assign(n, 0.0);
  parent_.assign(n, -1);
  open_gen_.assign(n, 0);
  closed_gen_.assign(n, 0);
  gen_ = 0;
  heap_.clear();
  heap_.reserve(n);
  cells_.reserve(1024);
  width_ = w;
  height_ = h;
  return std::string();
}

bool GlobalPlanner::isObstacleCell(int cx, int cy) const {
  if (cx < 0 || cy < 0 || cx >= width_ || cy >= height_) return params_.unknown_is_lethal;
  return obstacle_[static_cast<std::size_t>(cy) * width_ + cx] != 0;
}

double GlobalPlanner::pointClearanceGrid(const Eigen::Vector2d& g,
                                         const std::vector<Eigen::Vector2d>* extra_grid) const {
  const double cap_c = query_range_m_ / res_;
  double best = cap_c;
  const int x0 = static_cast<int>(std::floor(g.x() - cap_c)) - 1, x1 = static_cast<int>(std::floor(g.x() + cap_c)) + 1;
  const int y0 = static_cast<int>(std::floor(g.y() - cap_c)) - 1, y1 = static_cast<int>(std::floor(g.y() + cap_c)) + 1;
  for (int cy = y0; cy <= y1; ++cy)
    for (int cx = x0; cx <= x1; ++cx)
      if (isObstacleCell(cx, cy)) best = std::min(best, pointBoxDistance(g, cx, cy, cx + 1.0, cy + 1.0));
  if (extra_grid)
    for (const Eigen::Vector2d& q : *extra_grid) best = std::min(best, (q - g).norm());
  return best * res_;
}

double GlobalPlanner::clearanceAt(const Eigen::Vector2d& p_map, const std::vector<Eigen::Vector2d>* extra) const {
  if (!hasMap()) return 0.0;
  std::vector<Eigen::Vector2d> extra_grid;
  if (extra) {
    extra_grid.reserve(extra->size());
    for (const Eigen::Vector2d& q : *extra) extra_grid.push_back(map_.toGrid(q));
  }
  return pointClearanceGrid(map_.toGrid(p_map), extra ? &extra_grid : nullptr);
}

double GlobalPlanner::segmentBound(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double ca, double cb,
                                   double stop_below_m) const {
  // Lipschitz bound from the sampled cells' centre clearances; samples ≤ half a cell apart.
  const double len = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / 0.5)));
  const double half_step_m = 0.5 * (len / n) * res_;
  double bound = kInf;
  for (int k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) / n;
    const Eigen::Vector2d p = a + t * (b - a);
    const int cx = static_cast<int>(std::floor(p.x())), cy = static_cast<int>(std::floor(p.y()));
    if (cx < 0 || cy < 0 || cx >= width_ || cy >= height_) return 0.0;
    double c = work_[static_cast<std::size_t>(cy) * width_ + cx] - (p - Eigen::Vector2d(cx + 0.5, cy + 0.5)).norm() * res_;
    c = std::max({c, ca - t * len * res_, cb - (1.0 - t) * len * res_});
    bound = std::min(bound, c - half_step_m);
    if (bound < stop_below_m) return bound;
  }
  return bound;
}

double GlobalPlanner::segmentDistance(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double stop_below_m) const {
  // Exact: every obstacle square near the segment (in pieces, so a long diagonal does not scan
  // a huge box), and every extra point.
  const double cap_c = query_range_m_ / res_;
  double best = cap_c;
  const double stop_c = stop_below_m / res_;
  const double len = (b - a).norm();
  const int pieces = std::max(1, static_cast<int>(std::ceil(len / 16.0)));
  for (int k = 0; k < pieces; ++k) {
    const Eigen::Vector2d pa = a + (b - a) * (static_cast<double>(k) / pieces);
    const Eigen::Vector2d pb = a + (b - a) * (static_cast<double>(k + 1) / pieces);
    const int x0 = static_cast<int>(std::floor(std::min(pa.x(), pb.x()) - best)) - 1;
    const int x1 = static_cast<int>(std::floor(std::max(pa.x(), pb.x()) + best)) + 1;
    const int y0 = static_cast<int>(std::floor(std::min(pa.y(), pb.y()) - best)) - 1;
    const int y1 = static_cast<int>(std::floor(std::max(pa.y(), pb.y()) + best)) + 1;
    for (int cy = y0; cy <= y1; ++cy)
      for (int cx = x0; cx <= x1; ++cx) {
        if (!isObstacleCell(cx, cy)) continue;
        const double d = segmentBoxDistance(pa, pb, cx, cy, cx + 1.0, cy + 1.0);
        if (d < best) {
          best = d;
          if (best < stop_c) return best * res_;
        }
      }
  }
  for (const Eigen::Vector2d& q : extra_grid_) {
    best = std::min(best, pointSegmentDistance(q, a, b));
    if (best < stop_c) break;
  }
  return best * res_;
}

void GlobalPlanner::stampObstacles(const std::vector<Eigen::Vector2d>& points_map) {
  const double cap_c = query_range_m_ / res_;
  const int rc = static_cast<int>(std::ceil(cap_c)) + 1;
  for (const Eigen::Vector2d& pm : points_map) {
    if (!pm.allFinite()) continue;
    const Eigen::Vector2d q = map_.toGrid(pm);
    extra_grid_.push_back(q);
    const int qx = static_cast<int>(std::floor(q.x())), qy = static_cast<int>(std::floor(q.y()));
    for (int cy = std::max(0, qy - rc); cy <= std::min(height_ - 1, qy + rc); ++cy)
      for (int cx = std::max(0, qx - rc); cx <= std::min(width_ - 1, qx + rc); ++cx) {
        const float d = static_cast<float>((Eigen::Vector2d(cx + 0.5, cy + 0.5) - q).norm() * res_);
        float& c = work_[static_cast<std::size_t>(cy) * width_ + cx];
        if (d < c) c = d;
      }
    work_dirty_ = true;
  }
}

bool GlobalPlanner::attach(const Eigen::Vector2d& g, double max_cells, double min_clear_m, int& node) {
  candidates_.clear();
  const int x0 = static_cast<int>(std::floor(g.x() - max_cells)), x1 = static_cast<int>(std::floor(g.x() + max_cells));
  const int y0 = static_cast<int>(std::floor(g.y() - max_cells)), y1 = static_cast<int>(std::floor(g.y() + max_cells));
  for (int cy = std::max(0, y0); cy <= std::min(height_ - 1, y1); ++cy)
    for (int cx = std::max(0, x0); cx <= std::min(width_ - 1, x1); ++cx) {
      const std::int32_t idx = cy * width_ + cx;
      if (work_[idx] < lethal_m_) continue;
      const double d = (Eigen::Vector2d(cx + 0.5, cy + 0.5) - g).norm();
      if (d <= max_cells) candidates_.emplace_back(d, idx);
    }
  std::sort(candidates_.begin(), candidates_.end());
  for (const auto& c : candidates_) {
    const Eigen::Vector2d centre(c.second % width_ + 0.5, c.second / width_ + 0.5);
    if (segmentDistance(g, centre, min_clear_m) >= min_clear_m) {
      node = c.second;
      return true;
    }
  }
  return false;
}

bool GlobalPlanner::search(int start, int goal, int& expanded) {
  if (++gen_ == 0) {  // wrapped: forget every stamp
    std::fill(open_gen_.begin(), open_gen_.end(), 0u);
    std::fill(closed_gen_.begin(), closed_gen_.end(), 0u);
    gen_ = 1;
  }
  static const int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static const int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  const double w = params_.cost_weight;
  const int gx = goal % width_, gy = goal / width_;
  auto heuristic = [&](int x, int y) {
    const int dx = std::abs(x - gx), dy = std::abs(y - gy);
    const int lo = std::min(dx, dy), hi = std::max(dx, dy);
    return res_ * ((hi - lo) + kSqrt2 * lo);
  };
  auto cmp = [](const std::pair<double, std::int32_t>& a, const std::pair<double, std::int32_t>& b) {
    return a.first > b.first;
  };
  heap_.clear();
  g_[start] = 0.0;
  parent_[start] = -1;
  open_gen_[start] = gen_;
  heap_.emplace_back(heuristic(start % width_, start / width_), start);
  expanded = 0;
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), cmp);
    const std::int32_t u = heap_.back().second;
    heap_.pop_back();
    if (closed_gen_[u] == gen_) continue;
    closed_gen_[u] = gen_;
    ++expanded;
    if (u == goal) return true;
    const int ux = u % width_, uy = u / width_;
    const double cost_u = inflationCost(work_[u]);
    for (int k = 0; k < 8; ++k) {
      const int nx = ux + kDx[k], ny = uy + kDy[k];
      if (nx < 0 || ny < 0 || nx >= width_ || ny >= height_) continue;
      const std::int32_t v = ny * width_ + nx;
      if (closed_gen_[v] == gen_ || work_[v] < lethal_m_) continue;
      const double step = (k < 4 ? 1.0 : kSqrt2) * res_;
      const double ng = g_[u] + step * (1.0 + w * 0.5 * (cost_u + inflationCost(work_[v])));
      if (open_gen_[v] != gen_ || ng < g_[v]) {
        open_gen_[v] = gen_;
        g_[v] = ng;
        parent_[v] = u;
        heap_.emplace_back(ng + heuristic(nx, ny), v);
        std::push_heap(heap_.begin(), heap_.end(), cmp);
      }
    }
  }
  return false;
}

bool GlobalPlanner::plan(const Eigen::Vector2d& start_map, const Eigen::Vector2d& goal_map, GlobalPath& out,
                         std::string* reason, const std::vector<Eigen::Vector2d>* extra_obstacles_map) {
  out.clear();
  auto fail = [&](const std::string& why) {
    if (reason) *reason = why;
    return false;
  };
  if (!hasMap()) return fail("no map");
  if (!start_map.allFinite()) return fail("start is not finite");
  if (!goal_map.allFinite()) return fail("goal is not finite");
  const double r = params_.robot_radius_m;
  int scx, scy, gcx, gcy;
  if (!map_.cellOf(start_map, scx, scy)) return fail("start is outside the map");
  if (!map_.cellOf(goal_map, gcx, gcy)) return fail("goal is outside the map");

  if (work_dirty_) {
    work_ = clear_;  // same size: no allocation
    work_dirty_ = false;
  }
  extra_grid_.clear();
  if (extra_obstacles_map) stampObstacles(*extra_obstacles_map);
  const std::vector<Eigen::Vector2d>* extra = extra_grid_.empty() ? nullptr : &extra_grid_;

  const Eigen::Vector2d sg = map_.toGrid(start_map), gg = map_.toGrid(goal_map);
  std::ostringstream why;  // written only on failure
  why.precision(3);

  // Goal.
  const int goal_value = map_.at(gcx, gcy);
  if (goal_value < 0 && params_.unknown_is_lethal) return fail("goal is in unknown space");
  if (obstacle_[static_cast<std::size_t>(gcy) * width_ + gcx]) return fail("goal is inside an obstacle");
  const double c_goal = pointClearanceGrid(gg, extra);
  if (c_goal < r) {
    const bool observed = extra && pointClearanceGrid(gg, nullptr) >= r;
    why << "goal is within the robot radius of " << (observed ? "an observed obstacle" : "an obstacle")
        << " (clearance " << c_goal << " m < robot_radius_m " << r << ")";
    return fail(why.str());
  }
  int goal_node = -1;
  if (!attach(gg, 2.0, r, goal_node))
    return fail("goal: no traversable cell next to it keeps robot_radius_m clearance");

  // Start: a start within the robot radius (the robot grazed something) escapes to the
  // nearest traversable cell without coming much closer to the obstacle than it is.
  const double c_start = pointClearanceGrid(sg, extra);
  if (!(c_start > 0.0)) return fail("start is inside an obstacle or unknown cell");
  int start_node = -1;
  bool escaped = false;
  if (c_start < r || !attach(sg, 2.0, r, start_node)) {
    escaped = true;
    if (!attach(sg, params_.max_start_escape_m / res_, std::max(0.0, c_start - 0.5 * res_), start_node)) {
      why << "start is within the robot radius of an obstacle (clearance " << c_start
          << " m) and no free cell is within max_start_escape_m " << params_.max_start_escape_m << " m";
      return fail(why.str());
    }
  }

  int expanded = 0;
  const bool found = search(start_node, goal_node, expanded);
  out.expanded_cells = expanded;
  if (!found) {
    why << "no path: the goal is not connected to the start with robot_radius_m " << r << " m clearance";
    return fail(why.str());
  }
  cells_.clear();
  for (std::int32_t c = goal_node; c >= 0; c = parent_[c]) cells_.push_back(c);
  std::reverse(cells_.begin(), cells_.end());
  out.grid_cost = g_[goal_node];
  out.grid_length_m = 0.0;
  for (std::size_t i = 1; i < cells_.size(); ++i) {
    const bool diagonal = (cells_[i] % width_ != cells_[i - 1] % width_) && (cells_[i] / width_ != cells_[i - 1] / width_);
    out.grid_length_m += (diagonal ? kSqrt2 : 1.0) * res_;
  }

  // Polyline in grid coordinates with each point's clearance: start, cell centres, goal.
  grid_pts_.clear();
  grid_clear_.clear();
  auto push = [&](const Eigen::Vector2d& p, double c) {
    if (!grid_pts_.empty() && (grid_pts_.back() - p).squaredNorm() < 1e-18) {
      grid_clear_.back() = std::min(grid_clear_.back(), c);
      return;
    }
    grid_pts_.push_back(p);
    grid_clear_.push_back(c);
  };
  push(sg, c_start);
  const std::size_t fixed = escaped ? 1 : 0;  // the escape segment stays as it is
  for (const std::int32_t c : cells_) push(Eigen::Vector2d(c % width_ + 0.5, c / width_ + 0.5), work_[c]);
  push(gg, c_goal);

  // Line-of-sight shortcutting (greedy: from each anchor, as far as the line stays clear).
  const std::size_t n = grid_pts_.size();
  const double keep_m = r + params_.shortcut_margin_m;
  std::size_t kept = 0;  // grid_pts_ is compacted in place: [0, kept] are the output points
  std::size_t i = 0;
  while (i + 1 < n) {
    std::size_t best = i + 1;
    if (i >= fixed) {
      double min_c = std::min(grid_clear_[i], grid_clear_[i + 1]);
      for (std::size_t k = i + 2; k < n; ++k) {
        min_c = std::min(min_c, grid_clear_[k]);
        const double need = std::max(r, std::min(keep_m, min_c - res_));
        const double bound = segmentBound(grid_pts_[i], grid_pts_[k], grid_clear_[i], grid_clear_[k], need);
        bool ok = bound >= need;
        if (!ok && bound >= need - 1.5 * res_) ok = segmentDistance(grid_pts_[i], grid_pts_[k], need) >= need;
        if (!ok) break;
        best = k;
      }
    }
    grid_pts_[++kept] = grid_pts_[best];
    grid_clear_[kept] = grid_clear_[best];
    i = best;
  }
  grid_pts_.resize(kept + 1);
  grid_clear_.resize(kept + 1);

  out.start_escaped = escaped;
  out.min_clearance_m = query_range_m_;
  for (std::size_t k = fixed; k + 1 < grid_pts_.size(); ++k)
    out.min_clearance_m = std::min(out.min_clearance_m, segmentDistance(grid_pts_[k], grid_pts_[k + 1], -1.0));

  // Map frame, long segments split evenly.
  out.points.push_back(start_map);
  const double spacing_c = params_.waypoint_spacing_m / res_;
  for (std::size_t k = 1; k < grid_pts_.size(); ++k) {
    const Eigen::Vector2d& a = grid_pts_[k - 1];
    const Eigen::Vector2d& b = grid_pts_[k];
    const int parts = spacing_c > 0.0 ? std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing_c - 1e-9))) : 1;
    for (int j = 1; j < parts; ++j) out.points.push_back(map_.toMap(a + (b - a) * (static_cast<double>(j) / parts)));
    out.points.push_back(k + 1 == grid_pts_.size() ? goal_map : map_.toMap(b));
  }
  if (out.points.size() == 1) out.points.push_back(goal_map);
  out.cumulative_m.resize(out.points.size());
  out.cumulative_m[0] = 0.0;
  for (std::size_t k = 1; k < out.points.size(); ++k)
    out.cumulative_m[k] = out.cumulative_m[k - 1] + (out.points[k] - out.points[k - 1]).norm();
  out.length_m = out.cumulative_m.back();
  if (reason) reason->clear();
  return true;
}

bool GlobalPlanner::blocked(const GlobalPath& path, std::size_t from_index,
                            const std::vector<Eigen::Vector2d>& obstacles_map, double robot_radius_m,
                            const Eigen::Vector2d* from_point_map) {
  const std::size_t n = path.points.size();
  if (n == 0 || from_index >= n) return false;
  for (std::size_t k = from_index; k < n; ++k) {
    const Eigen::Vector2d a = (k == from_index && from_point_map) ? *from_point_map : path.points[k];
    const Eigen::Vector2d& b = k + 1 < n ? path.points[k + 1] : path.points[k];
    for (const Eigen::Vector2d& q : obstacles_map)
      if (pointSegmentDistance(q, a, b) < robot_radius_m) return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------

std::string validate(const PathFollowerParams& p) {
  std::ostringstream out;
  if (!(p.lookahead_m > 0.0 && std::isfinite(p.lookahead_m)))
    out << "path_follower/lookahead_m: must be > 0 (got " << p.lookahead_m << ")";
  else if (!(p.search_ahead_m > 0.0 && std::isfinite(p.search_ahead_m)))
    out << "path_follower/search_ahead_m: must be > 0 (got " << p.search_ahead_m << ")";
  return out.str();
}

PathFollower::PathFollower(const PathFollowerParams& params) : params_(params) {}

void PathFollower::setPath(const GlobalPath& path) {
  points_.assign(path.points.begin(), path.points.end());
  if (points_.size() == 1) points_.push_back(points_.front());
  cumulative_.resize(points_.size());
  for (std::size_t k = 0; k < points_.size(); ++k)
    cumulative_[k] = k == 0 ? 0.0 : cumulative_[k - 1] + (points_[k] - points_[k - 1]).norm();
  progress_m_ = 0.0;
  segment_ = 0;
}

Eigen::Vector2d PathFollower::pointAt(double s, std::size_t hint) const {
  std::size_t i = std::min(hint, points_.size() - 2);
  while (i + 2 < points_.size() && cumulative_[i + 1] < s) ++i;
  const double len = cumulative_[i + 1] - cumulative_[i];
  const double t = len > 0.0 ? std::clamp((s - cumulative_[i]) / len, 0.0, 1.0) : 1.0;
  return points_[i] + t * (points_[i + 1] - points_[i]);
}

Carrot PathFollower::update(const Eigen::Vector2d& robot) {
  Carrot c;
  if (!hasPath()) {
    c.point = c.projection = robot;
    c.is_goal = true;
    return c;
  }
  const double total = cumulative_.back();
  const double limit = progress_m_ + params_.search_ahead_m;
  double best_d = kInf, best_s = progress_m_;
  std::size_t best_seg = segment_;
  for (std::size_t i = segment_; i + 1 < points_.size() && cumulative_[i] <= limit; ++i) {
    const double len = cumulative_[i + 1] - cumulative_[i];
    if (len <= 0.0) continue;
    const Eigen::Vector2d ab = points_[i + 1] - points_[i];
    double s = cumulative_[i] + std::clamp((robot - points_[i]).dot(ab) / (len * len), 0.0, 1.0) * len;
    s = std::clamp(s, std::max(progress_m_, cumulative_[i]), std::min(limit, cumulative_[i + 1]));
    const Eigen::Vector2d q = points_[i] + ((s - cumulative_[i]) / len) * ab;
    const double d = (robot - q).norm();
    if (d < best_d) {
      best_d = d;
      best_s = s;
      best_seg = i;
    }
  }
  progress_m_ = std::max(progress_m_, best_s);
  segment_ = best_seg;
  c.segment = segment_;
  c.progress_m = progress_m_;
  c.projection = pointAt(progress_m_, segment_);
  c.cross_track_m = (robot - c.projection).norm();
  c.remaining_m = std::max(0.0, total - progress_m_);
  c.is_goal = progress_m_ + params_.lookahead_m >= total - 1e-9;
  c.point = c.is_goal ? points_.back() : pointAt(progress_m_ + params_.lookahead_m, segment_);
  return c;
}

}  // namespace planners
}  // namespace kiwi_controller

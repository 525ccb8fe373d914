// Global planner: A* cost equals an independent Dijkstra over brute-force clearances on random
// grids; every path keeps the robot radius from every obstacle square (dense brute-force
// check); doorways, unknown space, a start inside the inflation, goals within the radius,
// replanning around observed obstacles, blocked(), the path follower's carrot, and the route's
// carrot kept in sight past a wall's end.
#include "kiwi_controller/planners/global_planner.hpp"
#include "kiwi_controller/planners/route.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>
#include <queue>
#include <random>
#include <string>

// Counts heap allocations, to check the steady state allocates nothing.
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// GCC cannot see that this operator new is malloc: the pairing is right.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

using namespace kiwi_controller;
using namespace kiwi_controller::planners;
using world::OccupancyGrid;

namespace {

OccupancyGrid makeGrid(double width_m, double height_m, double res_m, std::int8_t fill = OccupancyGrid::kFree) {
  OccupancyGrid g;
  g.resolution_m = res_m;
  g.width = static_cast<int>(std::lround(width_m / res_m));
  g.height = static_cast<int>(std::lround(height_m / res_m));
  g.cells.assign(static_cast<std::size_t>(g.width) * g.height, fill);
  return g;
}

/// Sets the cells whose centres lie in [x0, x1] × [y0, y1] (grid frame, origin at (0, 0)).
void fillRect(OccupancyGrid& g, double x0, double y0, double x1, double y1, std::int8_t v) {
  for (int cy = 0; cy < g.height; ++cy)
    for (int cx = 0; cx < g.width; ++cx) {
      const double x = (cx + 0.5) * g.resolution_m, y = (cy + 0.5) * g.resolution_m;
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) g.at(cx, cy) = v;
    }
}

void addBorder(OccupancyGrid& g) {
  for (int cx = 0; cx < g.width; ++cx) g.at(cx, 0) = g.at(cx, g.height - 1) = OccupancyGrid::kOccupied;
  for (int cy = 0; cy < g.height; ++cy) g.at(0, cy) = g.at(g.width - 1, cy) = OccupancyGrid::kOccupied;
}

/// Brute force: distance [m] from a grid-coordinate point to every obstacle cell's square
/// (occupied ≥ 65; unknown and the outside of the map when `unknown_lethal`).
struct BruteClearance {
  BruteClearance(const OccupancyGrid& g, bool unknown_lethal) : grid(g), lethal_unknown(unknown_lethal) {
    for (int cy = 0; cy < g.height; ++cy)
      for (int cx = 0; cx < g.width; ++cx) {
        const int v = g.at(cx, cy);
        if (v >= 65 || (v < 0 && unknown_lethal)) cells.emplace_back(cx, cy);
      }
  }
  double gridPoint(const Eigen::Vector2d& p) const {
    double best = std::numeric_limits<double>::infinity();
    if (lethal_unknown)
      best = std::min({p.x(), p.y(), grid.width - p.x(), grid.height - p.y()});
    for (const auto& c : cells) {
      const double dx = std::max({c.first - p.x(), 0.0, p.x() - (c.first + 1.0)});
      const double dy = std::max({c.second - p.y(), 0.0, p.y() - (c.second + 1.0)});
      best = std::min(best, std::sqrt(dx * dx + dy * dy));
    }
    return std::max(best, 0.0) * grid.resolution_m;
  }
  double mapPoint(const Eigen::Vector2d& p_map) const { return gridPoint(grid.toGrid(p_map)); }
  /// Smallest clearance sampled every `step_m` along the path's segments from `from`.
  double alongPath(const GlobalPath& path, std::size_t from = 0, double step_m = 0.004) const {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = from; k + 1 < path.points.size(); ++k) {
      const Eigen::Vector2d a = path.points[k], b = path.points[k + 1];
      const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step_m)));
      for (int i = 0; i <= n; ++i) best = std::min(best, mapPoint(a + (b - a) * (double(i) / n)));
    }
    return best;
  }
  const OccupancyGrid& grid;
  bool lethal_unknown;
  std::vector<std::pair<int, int>> cells;
};

double costOf(double d, double r, double big_r) {
  if (d >= big_r) return 0.0;
  if (d <= r) return 1.0;
  const double x = (big_r - d) / (big_r - r);
  return x * x;
}

/// Independent Dijkstra over cell centres: traversable iff brute clearance ≥ √(r² + 2res²),
/// 8-connected, edge = length × (1 + w·(c(a) + c(b))/2). Returns +inf when unreachable.
double dijkstra(const OccupancyGrid& g, const std::vector<double>& clearance, double r, double big_r, double w,
                int start, int goal) {
  const double res = g.resolution_m, lethal = std::sqrt(r * r + 2.0 * res * res);
  std::vector<double> dist(clearance.size(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
  dist[start] = 0.0;
  pq.emplace(0.0, start);
  while (!pq.empty()) {
    const auto [d, u] = pq.top();
    pq.pop();
    if (d > dist[u]) continue;
    if (u == goal) return d;
    const int ux = u % g.width, uy = u / g.width;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int nx = ux + dx, ny = uy + dy;
        if (nx < 0 || ny < 0 || nx >= g.width || ny >= g.height) continue;
        const int v = ny * g.width + nx;
        if (clearance[v] < lethal) continue;
        const double len = std::hypot(double(dx), double(dy)) * res;
        const double nd = d + len * (1.0 + w * 0.5 * (costOf(clearance[u], r, big_r) + costOf(clearance[v], r, big_r)));
        if (nd < dist[v]) {
          dist[v] = nd;
          pq.emplace(nd, v);
        }
      }
  }
  return std::numeric_limits<double>::infinity();
}

/// y where the path crosses the line x = x0 (map frame), NaN if it does not.
double crossingY(const GlobalPath& path, double x0) {
  for (std::size_t k = 0; k + 1 < path.points.size(); ++k) {
    const Eigen::Vector2d a = path.points[k], b = path.points[k + 1];
    if ((a.x() - x0) * (b.x() - x0) <= 0.0 && a.x() != b.x()) return a.y() + (b.y() - a.y()) * (x0 - a.x()) / (b.x() - a.x());
  }
  return std::nan("");
}

/// 10 × 6 m room (0.05 m) with a 0.2 m wall at x = 5 and doors [y0, y1].
OccupancyGrid doorRoom(const std::vector<std::pair<double, double>>& doors) {
  OccupancyGrid g = makeGrid(10.0, 6.0, 0.05);
  addBorder(g);
  fillRect(g, 4.9, 0.0, 5.1, 6.0, OccupancyGrid::kOccupied);
  for (const auto& d : doors) fillRect(g, 4.9, d.first, 5.1, d.second, OccupancyGrid::kFree);
  return g;
}

}  // namespace

TEST(GlobalPlannerParams, ValidateNamesTheField) {
  GlobalPlannerParams p;
  EXPECT_EQ(validate(p), "");
  p.inflation_radius_m = 0.3;
  EXPECT_NE(validate(p).find("inflation_radius_m"), std::string::npos);
  p = GlobalPlannerParams();
  p.robot_radius_m = 0.0;
  EXPECT_NE(validate(p).find("robot_radius_m"), std::string::npos);
  p = GlobalPlannerParams();
  p.occupied_threshold = 0;
  EXPECT_NE(validate(p).find("occupied_threshold"), std::string::npos);
  p = GlobalPlannerParams();
  p.waypoint_spacing_m = -1.0;
  EXPECT_NE(validate(p).find("waypoint_spacing_m"), std::string::npos);
  PathFollowerParams f;
  EXPECT_EQ(validate(f), "");
  f.lookahead_m = 0.0;
  EXPECT_NE(validate(f).find("lookahead_m"), std::string::npos);

  GlobalPlanner planner;
  OccupancyGrid g = makeGrid(2.0, 2.0, 0.05);
  g.cells.pop_back();
  EXPECT_NE(planner.setMap(g).find("map.cells"), std::string::npos);
  EXPECT_FALSE(planner.hasMap());
  g = makeGrid(2.0, 2.0, 0.05);
  g.resolution_m = 0.0;
  EXPECT_NE(planner.setMap(g).find("map.resolution_m"), std::string::npos);
}

TEST(GlobalPlanner, CentreClearanceIsTheExactDistanceToObstacleSquares) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 6; ++trial) {
    OccupancyGrid g = makeGrid(4.0, 3.0, 0.1);
    std::uniform_int_distribution<int> cx(0, g.width - 1), cy(0, g.height - 1), val(0, 9);
    for (int k = 0; k < 25; ++k) g.at(cx(rng), cy(rng)) = val(rng) < 7 ? OccupancyGrid::kOccupied : OccupancyGrid::kUnknown;
    GlobalPlannerParams p;
    p.robot_radius_m = 0.2;
    p.unknown_is_lethal = trial % 2 == 0;
    GlobalPlanner planner(p);
    ASSERT_EQ(planner.setMap(g), "");
    const BruteClearance brute(g, p.unknown_is_lethal);
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x)
        ASSERT_NEAR(planner.cellClearance(x, y), brute.gridPoint(Eigen::Vector2d(x + 0.5, y + 0.5)), 1e-5)
            << "cell " << x << "," << y;
    std::uniform_real_distribution<double> ux(0.0, 4.0), uy(0.0, 3.0);
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector2d q(ux(rng), uy(rng));
      const double exact = brute.mapPoint(q);
      EXPECT_NEAR(planner.clearanceAt(q), std::min(exact, planner.queryRange()), 1e-9);
    }
  }
}

TEST(GlobalPlanner, RandomGridsCostEqualsIndependentDijkstraAndKeepsTheRadius) {
  std::mt19937 rng(42);
  int planned = 0, unreachable = 0;
  for (int trial = 0; trial < 24; ++trial) {
    std::uniform_int_distribution<int> size(30, 55);
    OccupancyGrid g = makeGrid(size(rng) * 0.1, size(rng) * 0.1, 0.1);
    std::uniform_real_distribution<double> ux(0.0, g.width * 0.1), uy(0.0, g.height * 0.1), ul(0.1, 1.2);
    const int blobs = 6 + trial % 8;
    for (int k = 0; k < blobs; ++k) {
      const double x = ux(rng), y = uy(rng);
      fillRect(g, x, y, x + ul(rng), y + ul(rng), k % 4 == 3 ? OccupancyGrid::kUnknown : OccupancyGrid::kOccupied);
    }
    GlobalPlannerParams p;
    p.robot_radius_m = std::uniform_real_distribution<double>(0.12, 0.3)(rng);
    p.inflation_radius_m = p.robot_radius_m + 0.35;
    p.cost_weight = trial % 3 == 0 ? 0.0 : 3.0;
    p.unknown_is_lethal = trial % 5 != 4;
    GlobalPlanner planner(p);
    ASSERT_EQ(planner.setMap(g), "");
    const BruteClearance brute(g, p.unknown_is_lethal);
    std::vector<double> clearance(g.cells.size());
    std::vector<int> free_cells;
    const double lethal = std::sqrt(p.robot_radius_m * p.robot_radius_m + 2.0 * 0.01);
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) {
        const int i = y * g.width + x;
        clearance[i] = brute.gridPoint(Eigen::Vector2d(x + 0.5, y + 0.5));
        if (clearance[i] >= lethal) free_cells.push_back(i);
      }
    if (free_cells.size() < 2) continue;
    std::uniform_int_distribution<std::size_t> pick(0, free_cells.size() - 1);
    for (int q = 0; q < 6; ++q) {
      const int s = free_cells[pick(rng)], t = free_cells[pick(rng)];
      if (s == t) continue;
      const Eigen::Vector2d start = g.cellCenter(s % g.width, s / g.width);
      const Eigen::Vector2d goal = g.cellCenter(t % g.width, t / g.width);
      const double expected = dijkstra(g, clearance, p.robot_radius_m, p.inflation_radius_m, p.cost_weight, s, t);
      GlobalPath path;
      std::string reason;
      const bool ok = planner.plan(start, goal, path, &reason);
      if (!std::isfinite(expected)) {
        EXPECT_FALSE(ok) << "trial " << trial;
        EXPECT_NE(reason.find("no path"), std::string::npos) << reason;
        ++unreachable;
        continue;
      }
      ASSERT_TRUE(ok) << "trial " << trial << ": " << reason;
      ++planned;
      EXPECT_NEAR(path.grid_cost, expected, 1e-5 * expected) << "trial " << trial;
      if (p.cost_weight == 0.0) {
        EXPECT_NEAR(path.grid_length_m, expected, 1e-5 * expected);
      }
      EXPECT_FALSE(path.start_escaped);
      EXPECT_EQ(path.points.front(), start);
      EXPECT_EQ(path.points.back(), goal);
      EXPECT_LE(path.length_m, path.grid_length_m + 1e-9);  // shortcuts only shorten
      const double along = brute.alongPath(path);
      EXPECT_GE(along, p.robot_radius_m - 1e-9) << "trial " << trial;
      EXPECT_GE(path.min_clearance_m, p.robot_radius_m - 1e-9);
      EXPECT_LE(path.min_clearance_m, along + 1e-9);  // a lower bound of the sampled minimum
      for (std::size_t k = 1; k < path.points.size(); ++k)
        EXPECT_LE((path.points[k] - path.points[k - 1]).norm(), p.waypoint_spacing_m + 1e-9);
    }
  }
  std::printf("[ random grids ] %d plans equal to Dijkstra, %d unreachable pairs refused\n", planned, unreachable);
  EXPECT_GT(planned, 60);
  EXPECT_GT(unreachable, 3);
}

TEST(GlobalPlanner, DoorwayWideEnoughIsUsedNarrowOneIsRefusedWithAReason) {
  GlobalPlannerParams p;  // robot radius 0.35
  const Eigen::Vector2d start(2.0, 1.5), goal(8.0, 4.5);
  for (const double width : {1.0, 0.8}) {
    const OccupancyGrid g = doorRoom({{3.0 - width / 2, 3.0 + width / 2}});
    GlobalPlanner planner(p);
    ASSERT_EQ(planner.setMap(g), "");
    GlobalPath path;
    std::string reason;
    ASSERT_TRUE(planner.plan(start, goal, path, &reason)) << width << ": " << reason;
    const double y = crossingY(path, 5.0);
    EXPECT_GE(y, 3.0 - width / 2 + 0.35 - 1e-9);
    EXPECT_LE(y, 3.0 + width / 2 - 0.35 + 1e-9);
    EXPECT_GE(BruteClearance(g, true).alongPath(path), 0.35 - 1e-9);
    std::printf("[ doorway %.1f m ] length %.3f m (grid %.3f m), %zu points, min clearance %.3f m\n", width,
                path.length_m, path.grid_length_m, path.points.size(), path.min_clearance_m);
  }
  const OccupancyGrid g = doorRoom({{2.7, 3.3}});
  GlobalPlanner planner(p);
  ASSERT_EQ(planner.setMap(g), "");
  GlobalPath path;
  std::string reason;
  EXPECT_FALSE(planner.plan(start, goal, path, &reason));
  EXPECT_NE(reason.find("no path"), std::string::npos) << reason;
  EXPECT_NE(reason.find("robot_radius_m"), std::string::npos) << reason;
}

TEST(GlobalPlanner, UnknownCellsAreLethalUnlessConfigured) {
  OccupancyGrid g = makeGrid(8.0, 4.0, 0.05);
  fillRect(g, 3.5, 0.0, 4.5, 4.0, OccupancyGrid::kUnknown);  // a band of unknown across the map
  const Eigen::Vector2d start(1.5, 2.0), goal(6.5, 2.0);
  GlobalPlannerParams p;
  GlobalPlanner lethal(p);
  ASSERT_EQ(lethal.setMap(g), "");
  GlobalPath path;
  std::string reason;
  EXPECT_FALSE(lethal.plan(start, goal, path, &reason));
  EXPECT_NE(reason.find("no path"), std::string::npos) << reason;
  EXPECT_FALSE(lethal.plan(start, Eigen::Vector2d(4.0, 2.0), path, &reason));
  EXPECT_EQ(reason, "goal is in unknown space");

  // The outside of the map counts as unknown: a path along the map's edge keeps the radius.
  ASSERT_TRUE(lethal.plan(Eigen::Vector2d(0.5, 0.5), Eigen::Vector2d(2.8, 0.5), path, &reason)) << reason;
  EXPECT_GE(BruteClearance(g, true).alongPath(path), 0.35 - 1e-9);

  p.unknown_is_lethal = false;
  GlobalPlanner permissive(p);
  ASSERT_EQ(permissive.setMap(g), "");
  ASSERT_TRUE(permissive.plan(start, goal, path, &reason)) << reason;
  EXPECT_NEAR(path.length_m, 5.0, 1e-9);  // straight through
}

TEST(GlobalPlanner, StartInsideTheInflationEscapesGoalInsideFails) {
  const OccupancyGrid g = doorRoom({{2.5, 3.5}});
  GlobalPlannerParams p;
  GlobalPlanner planner(p);
  ASSERT_EQ(planner.setMap(g), "");
  const BruteClearance brute(g, true);
  // Grazed: the robot's centre 0.2 m from the wall (radius 0.35).
  const Eigen::Vector2d start(4.7, 1.0), goal(8.0, 4.5);
  ASSERT_NEAR(brute.mapPoint(start), 0.2, 1e-9);
  GlobalPath path;
  std::string reason;
  ASSERT_TRUE(planner.plan(start, goal, path, &reason)) << reason;
  EXPECT_TRUE(path.start_escaped);
  EXPECT_EQ(path.points.front(), start);
  EXPECT_GE(brute.mapPoint(path.points[1]), planner.lethalClearance() - 1e-9);
  EXPECT_LE((path.points[1] - start).norm(), p.max_start_escape_m);
  EXPECT_GE(brute.alongPath(path, 0), 0.2 - 0.5 * g.resolution_m);  // the escape does not close in
  EXPECT_GE(brute.alongPath(path, 1), 0.35 - 1e-9);                  // the rest keeps the radius

  // Too deep for the escape distance.
  GlobalPlannerParams tight = p;
  tight.max_start_escape_m = 0.1;
  GlobalPlanner short_escape(tight);
  ASSERT_EQ(short_escape.setMap(g), "");
  EXPECT_FALSE(short_escape.plan(start, goal, path, &reason));
  EXPECT_NE(reason.find("max_start_escape_m"), std::string::npos) << reason;
  EXPECT_FALSE(planner.plan(Eigen::Vector2d(5.0, 1.0), goal, path, &reason));
  EXPECT_EQ(reason, "start is inside an obstacle or unknown cell");

  // Goals.
  EXPECT_FALSE(planner.plan(Eigen::Vector2d(2.0, 2.0), Eigen::Vector2d(5.3, 1.0), path, &reason));
  EXPECT_EQ(reason.rfind("goal is within the robot radius of an obstacle", 0), 0u) << reason;
  EXPECT_FALSE(planner.plan(Eigen::Vector2d(2.0, 2.0), Eigen::Vector2d(11.0, 1.0), path, &reason));
  EXPECT_EQ(reason, "goal is outside the map");
  const std::vector<Eigen::Vector2d> person{{8.0, 4.3}};
  EXPECT_FALSE(planner.plan(Eigen::Vector2d(2.0, 2.0), goal, path, &reason, &person));
  EXPECT_EQ(reason.rfind("goal is within the robot radius of an observed obstacle", 0), 0u) << reason;
}

TEST(GlobalPlanner, BlockedDoorwayReplansThroughTheOtherDoor) {
  const OccupancyGrid g = doorRoom({{1.0, 2.0}, {4.0, 5.0}});
  GlobalPlannerParams p;
  GlobalPlanner planner(p);
  ASSERT_EQ(planner.setMap(g), "");
  const Eigen::Vector2d start(2.0, 1.5), goal(8.0, 1.5);
  GlobalPath direct;
  std::string reason;
  ASSERT_TRUE(planner.plan(start, goal, direct, &reason)) << reason;
  EXPECT_NEAR(crossingY(direct, 5.0), 1.5, 0.15 + 1e-9);

  std::vector<Eigen::Vector2d> door_blocked;  // what the laser sees in the lower door
  for (double y = 1.0; y <= 2.0 + 1e-9; y += 0.05) door_blocked.emplace_back(4.95, y);
  EXPECT_TRUE(GlobalPlanner::blocked(direct, 0, door_blocked, p.robot_radius_m));

  GlobalPath around;
  ASSERT_TRUE(planner.plan(start, goal, around, &reason, &door_blocked)) << reason;
  const double y = crossingY(around, 5.0);
  EXPECT_GE(y, 4.0 + 0.35 - 1e-9);
  EXPECT_LE(y, 5.0 - 0.35 + 1e-9);
  EXPECT_FALSE(GlobalPlanner::blocked(around, 0, door_blocked, p.robot_radius_m));
  // Brute force: the new path keeps the radius from the map and from the observed points.
  const BruteClearance brute(g, true);
  for (std::size_t k = 0; k + 1 < around.points.size(); ++k) {
    const Eigen::Vector2d a = around.points[k], b = around.points[k + 1];
    for (int i = 0; i <= 200; ++i) {
      const Eigen::Vector2d q = a + (b - a) * (i / 200.0);
      EXPECT_GE(brute.mapPoint(q), 0.35 - 1e-9);
      for (const Eigen::Vector2d& o : door_blocked) ASSERT_GE((q - o).norm(), 0.35 - 1e-9);
    }
  }
  // The observed points were for that call only.
  GlobalPath again;
  ASSERT_TRUE(planner.plan(start, goal, again, &reason)) << reason;
  EXPECT_NEAR(again.length_m, direct.length_m, 1e-12);
  EXPECT_GT(around.length_m, direct.length_m + 2.0);
}

TEST(GlobalPlanner, BlockedChecksOnlyTheRemainingPath) {
  GlobalPath path;
  path.points = {{0.0, 0.0}, {2.0, 0.0}, {2.0, 2.0}, {4.0, 2.0}};
  const double r = 0.35;
  EXPECT_TRUE(GlobalPlanner::blocked(path, 0, {{1.0, 0.34}}, r));
  EXPECT_FALSE(GlobalPlanner::blocked(path, 0, {{1.0, 0.36}}, r));
  EXPECT_TRUE(GlobalPlanner::blocked(path, 0, {{2.3, 1.0}}, r));       // 0.30 from the 2nd segment
  EXPECT_FALSE(GlobalPlanner::blocked(path, 0, {{2.4, 1.0}}, r));      // 0.40
  EXPECT_FALSE(GlobalPlanner::blocked(path, 1, {{1.0, 0.2}}, r));      // behind: segment 0 is passed
  EXPECT_TRUE(GlobalPlanner::blocked(path, 2, {{4.2, 2.0}}, r));       // beyond the goal, within r of it
  const Eigen::Vector2d robot_on_path(1.5, 0.0);
  EXPECT_FALSE(GlobalPlanner::blocked(path, 0, {{1.0, 0.2}}, r, &robot_on_path));  // already passed
  EXPECT_TRUE(GlobalPlanner::blocked(path, 0, {{1.8, 0.2}}, r, &robot_on_path));
  EXPECT_FALSE(GlobalPlanner::blocked(path, 0, {}, r));
}

TEST(GlobalPlanner, RotatedMapFramePlansTheSamePath) {
  OccupancyGrid g = doorRoom({{2.5, 3.5}});
  GlobalPlanner plain;
  ASSERT_EQ(plain.setMap(g), "");
  GlobalPath a, b;
  std::string reason;
  // Start and goal off the cell boundaries (a rotation moves a boundary point by 1e-15).
  const Eigen::Vector2d start(2.013, 1.521), goal(8.032, 4.467);
  ASSERT_TRUE(plain.plan(start, goal, a, &reason)) << reason;
  g.origin = Eigen::Vector3d(1.0, -2.0, 0.4);
  GlobalPlanner rotated;
  ASSERT_EQ(rotated.setMap(g), "");
  const double c = std::cos(0.4), s = std::sin(0.4);
  auto toMap = [&](const Eigen::Vector2d& p) { return Eigen::Vector2d(1.0 + c * p.x() - s * p.y(), -2.0 + s * p.x() + c * p.y()); };
  ASSERT_TRUE(rotated.plan(toMap(start), toMap(goal), b, &reason)) << reason;
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t k = 0; k < a.points.size(); ++k) EXPECT_LT((toMap(a.points[k]) - b.points[k]).norm(), 1e-9);
  EXPECT_NEAR(a.length_m, b.length_m, 1e-9);
}

TEST(PathFollower, CarrotAheadMonotoneAndEndsAtTheGoal) {
  GlobalPath path;
  path.points = {{0.0, 0.0}, {4.0, 0.0}, {4.0, 3.0}};
  PathFollowerParams fp;
  fp.lookahead_m = 1.0;
  PathFollower follower(fp);
  follower.setPath(path);
  Carrot c = follower.update({1.0, 0.2});
  EXPECT_NEAR(c.progress_m, 1.0, 1e-12);
  EXPECT_LT((c.projection - Eigen::Vector2d(1.0, 0.0)).norm(), 1e-12);
  EXPECT_LT((c.point - Eigen::Vector2d(2.0, 0.0)).norm(), 1e-12);
  EXPECT_NEAR(c.cross_track_m, 0.2, 1e-12);
  EXPECT_FALSE(c.is_goal);
  c = follower.update({2.5, -0.1});
  EXPECT_NEAR(c.progress_m, 2.5, 1e-12);
  c = follower.update({3.8, 0.1});  // the carrot turns the corner
  EXPECT_LT((c.point - Eigen::Vector2d(4.0, 0.8)).norm(), 1e-12);
  EXPECT_NEAR(c.remaining_m, 7.0 - 3.8, 1e-12);
  c = follower.update({0.5, 0.0});  // pushed back: progress does not go back
  EXPECT_NEAR(c.progress_m, 3.8, 1e-12);
  EXPECT_LT((c.point - Eigen::Vector2d(4.0, 0.8)).norm(), 1e-12);
  c = follower.update({4.1, 1.5});
  EXPECT_NEAR(c.progress_m, 5.5, 1e-12);
  EXPECT_FALSE(c.is_goal);
  c = follower.update({4.1, 2.2});
  EXPECT_NEAR(c.progress_m, 6.2, 1e-12);
  EXPECT_TRUE(c.is_goal);
  EXPECT_EQ(c.point, Eigen::Vector2d(4.0, 3.0));

  // A U-turn path that comes back next to its start: the projection stays at the start.
  GlobalPath u;
  u.points = {{0.0, 0.0}, {3.0, 0.0}, {3.0, 0.5}, {0.0, 0.5}};
  follower.setPath(u);
  c = follower.update({0.2, 0.45});
  EXPECT_NEAR(c.progress_m, 0.2, 1e-12);
  EXPECT_EQ(c.segment, 0u);

  // A noisy walk with setbacks: progress never decreases; it ends at the goal.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.08);
  follower.setPath(path);
  double last = 0.0;
  Eigen::Vector2d robot(0.0, 0.0);
  for (int k = 0; k < 200 && !(c = follower.update(robot)).is_goal; ++k) {
    ASSERT_GE(c.progress_m, last);
    EXPECT_NEAR(c.point.x() >= 4.0 - 1e-12 ? 4.0 + c.point.y() : c.point.x(), c.progress_m + 1.0, 1e-9);
    last = c.progress_m;
    const Eigen::Vector2d step = (c.point - robot).normalized() * (k % 7 == 6 ? -0.1 : 0.12);
    robot += step + Eigen::Vector2d(noise(rng), noise(rng));
  }
  EXPECT_TRUE(c.is_goal);
  EXPECT_EQ(c.point, Eigen::Vector2d(4.0, 3.0));
}

namespace {

/// A 6 x 4 m room with a 0.1 m wall at x = 3 from the south border up to y = 2.2, and the
/// points a laser sees on the wall (both faces and its end, every 0.05 m).
struct WallEndRoom {
  OccupancyGrid grid = makeGrid(6.0, 4.0, 0.05);
  std::vector<Eigen::Vector2d> wall;
  WallEndRoom() {
    addBorder(grid);
    fillRect(grid, 2.95, 0.0, 3.05, 2.2, OccupancyGrid::kOccupied);
    for (double y = 0.05; y <= 2.2 + 1e-9; y += 0.05) {
      wall.emplace_back(2.95, y);
      wall.emplace_back(3.05, y);
    }
    wall.emplace_back(3.0, 2.2);
  }
  /// The line robot → p keeps `radius` from every wall point (or, from a point the robot is
  /// already nearer than that, does not come closer than the robot is).
  bool inSight(const Eigen::Vector2d& robot, const Eigen::Vector2d& p, double radius) const {
    for (const Eigen::Vector2d& q : wall) {
      const Eigen::Vector2d ab = p - robot;
      const double t = ab.squaredNorm() > 0.0 ? std::clamp((q - robot).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
      if ((robot + t * ab - q).norm() < std::min(radius, (q - robot).norm() - 1e-3) - 1e-9) return false;
    }
    return true;
  }
};

double distanceToPath(const GlobalPath& path, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k + 1 < path.points.size(); ++k) {
    const Eigen::Vector2d a = path.points[k], ab = path.points[k + 1] - a;
    const double t = ab.squaredNorm() > 0.0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

}  // namespace

TEST(Route, CarrotRoundAWallEndStaysInSight) {
  // A U-turn round the end of the wall, from its west side to its east side. With the 1 m
  // lookahead the carrot stays in sight all the way: the rule leaves it where it is (it
  // must not shorten the carrot in every turn). With a 2.5 m lookahead the carrot comes
  // round onto the east leg while the robot is still on the west leg — behind the wall, where
  // a local planner scoring the straight distance to it is pulled into the wall; the rule
  // moves it back along the path to the farthest point in a straight line's sight.
  const WallEndRoom room;
  GlobalPlannerParams gp;
  GlobalPlanner planner(gp);
  ASSERT_EQ(planner.setMap(room.grid), "");
  for (const double lookahead : {1.0, 2.5})
    for (const bool sight : {false, true}) {
      SCOPED_TRACE(std::string(sight ? "carrot kept in sight" : "carrot on the path") + ", lookahead " +
                   std::to_string(lookahead));
      RouteParams rp;
      rp.follower.lookahead_m = lookahead;
      rp.carrot_in_sight = sight;
      Route route(&planner, rp);
      std::string reason;
      ASSERT_TRUE(route.start(0.0, {2.0, 0.6}, {4.0, 0.6}, reason)) << reason;
      const GlobalPath path = route.path();
      ASSERT_GT(path.length_m, 4.0);  // round the wall's end, not through it
      PathFollower walk;
      walk.setPath(path);
      int out_of_sight = 0, moved_back = 0, steps = 0;
      for (double s = 0.0; s < path.length_m - lookahead; s += 0.05, ++steps) {
        const Eigen::Vector2d robot = walk.pointAtArc(s);
        RouteStep step;
        route.update(0.0, robot, room.wall, step);
        ASSERT_FALSE(step.replanned);  // on the path something of it is always in sight
        EXPECT_LT(distanceToPath(path, step.local_goal), 1e-9);
        const Eigen::Vector2d ahead = walk.pointAtArc(s + lookahead);
        if (!room.inSight(robot, step.local_goal, rp.sight_radius_m)) ++out_of_sight;
        if ((step.local_goal - ahead).norm() > 1e-6) ++moved_back;
      }
      EXPECT_GT(steps, 30);
      EXPECT_EQ(route.replans(), 0);
      if (sight) {
        EXPECT_EQ(out_of_sight, 0);
      } else {
        EXPECT_EQ(moved_back, 0);
      }
      if (lookahead < 2.0) {
        EXPECT_EQ(out_of_sight, 0);
        EXPECT_EQ(moved_back, 0);
      } else if (sight) {
        EXPECT_GT(moved_back, 3);
      } else {
        EXPECT_GT(out_of_sight, 3);
      }
    }
}

TEST(Route, RobotBehindAWallOffItsPathReplansFromWhereItIs) {
  // The path runs from the north-east over the wall's end down its west side; the robot
  // overshot the turn and stands east of the wall below its end: nothing of the path ahead
  // is in sight. The route replans from the robot (a path that leads round the wall's end)
  // and its carrot is in sight; without the sight rule the carrot stays behind the wall.
  const WallEndRoom room;
  GlobalPlannerParams gp;
  GlobalPlanner planner(gp);
  ASSERT_EQ(planner.setMap(room.grid), "");
  const Eigen::Vector2d overshot(3.5, 1.2);
  for (const bool sight : {false, true}) {
    SCOPED_TRACE(sight ? "carrot kept in sight" : "carrot 1 m ahead");
    RouteParams rp;
    rp.carrot_in_sight = sight;
    Route route(&planner, rp);
    std::string reason;
    ASSERT_TRUE(route.start(0.0, {4.2, 3.2}, {2.0, 0.6}, reason)) << reason;
    RouteStep step;
    route.update(0.0, {4.2, 3.2}, room.wall, step);
    EXPECT_FALSE(step.replanned);
    route.update(0.1, {3.9, 2.9}, room.wall, step);
    EXPECT_FALSE(step.replanned);
    route.update(0.2, overshot, room.wall, step);
    EXPECT_EQ(step.replanned, sight);
    EXPECT_EQ(room.inSight(overshot, step.local_goal, rp.sight_radius_m), sight);
    EXPECT_EQ(route.replans(), sight ? 1 : 0);
    if (sight) {
      // The new path starts where the robot is and goes round the wall's end.
      EXPECT_LT((route.path().points.front() - overshot).norm(), 0.05);
      double top = 0.0;
      for (const Eigen::Vector2d& p : route.path().points) top = std::max(top, p.y());
      EXPECT_GE(top, 2.2 + gp.robot_radius_m - 1e-9);
      // At most one replan per blocked_check_period_s while still out of sight.
      route.update(0.3, overshot, room.wall, step);
      EXPECT_FALSE(step.replanned);
    }
  }
}

TEST(GlobalPlanner, BenchmarkOffice20x14m) {
  // 400 × 280 cells: outer walls, a corridor with 1.0 m doors, columns and desks.
  OccupancyGrid g = makeGrid(20.0, 14.0, 0.05);
  addBorder(g);
  fillRect(g, 0.0, 6.0, 20.0, 6.15, OccupancyGrid::kOccupied);
  fillRect(g, 0.0, 8.0, 20.0, 8.15, OccupancyGrid::kOccupied);
  for (double x : {2.0, 7.0, 12.0, 17.0}) {
    fillRect(g, x, 6.0, x + 1.0, 6.15, OccupancyGrid::kFree);
    fillRect(g, x + 1.5, 8.0, x + 2.5, 8.15, OccupancyGrid::kFree);
  }
  for (double x : {5.0, 10.0, 15.0}) {
    fillRect(g, x, 0.0, x + 0.15, 6.0, OccupancyGrid::kOccupied);
    fillRect(g, x, 8.15, x + 0.15, 14.0, OccupancyGrid::kOccupied);
  }
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> ux(0.5, 19.0), uy0(0.5, 5.0), uy1(9.0, 13.0);
  for (int k = 0; k < 30; ++k) {
    const double x = ux(rng), y = k % 2 ? uy0(rng) : uy1(rng);
    fillRect(g, x, y, x + (k % 3 ? 0.3 : 1.2), y + (k % 3 ? 0.3 : 0.6), OccupancyGrid::kOccupied);
  }
  GlobalPlanner planner;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(planner.setMap(g), "");
  const double set_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::uniform_real_distribution<double> px(0.5, 19.5), py(0.5, 13.5);
  std::vector<Eigen::Vector2d> free_points;
  while (free_points.size() < 40) {
    const Eigen::Vector2d q(px(rng), py(rng));
    if (planner.clearanceAt(q) >= 0.45) free_points.push_back(q);
  }
  GlobalPath path;
  std::string reason;
  double total_ms = 0.0, max_ms = 0.0, total_expanded = 0.0;
  int found = 0;
  for (std::size_t k = 0; k + 1 < free_points.size(); k += 2) {
    const auto a = std::chrono::steady_clock::now();
    const bool ok = planner.plan(free_points[k], free_points[k + 1], path, &reason);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
    total_ms += ms;
    max_ms = std::max(max_ms, ms);
    total_expanded += path.expanded_cells;
    found += ok;
    EXPECT_TRUE(ok) << reason;
  }
  std::printf("[ benchmark 400x280 ] setMap %.1f ms; %d plans: mean %.2f ms, max %.2f ms, mean %.0f cells expanded\n",
              set_ms, found, total_ms / 20.0, max_ms, total_expanded / 20.0);
  // Worst case: the goal's room sealed by observed points, so A* exhausts every reachable cell.
  std::vector<Eigen::Vector2d> seal;
  for (double x = 17.0; x <= 18.0 + 1e-9; x += 0.05) seal.emplace_back(x, 6.07);
  const auto a = std::chrono::steady_clock::now();
  EXPECT_FALSE(planner.plan(Eigen::Vector2d(1.0, 7.0), Eigen::Vector2d(17.5, 3.0), path, &reason, &seal));
  const double fail_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
  EXPECT_NE(reason.find("no path"), std::string::npos) << reason;
  std::printf("[ benchmark 400x280 ] unreachable goal: %.2f ms, %d cells expanded\n", fail_ms, path.expanded_cells);
}

TEST(GlobalPlanner, SteadyStatePlansDoNotAllocate) {
  const OccupancyGrid g = doorRoom({{1.0, 2.0}, {4.0, 5.0}});
  GlobalPlanner planner;
  ASSERT_EQ(planner.setMap(g), "");
  std::vector<Eigen::Vector2d> door_blocked;
  for (double y = 1.0; y <= 2.0 + 1e-9; y += 0.05) door_blocked.emplace_back(4.95, y);
  GlobalPath path;
  std::string reason;
  const Eigen::Vector2d start(2.0, 1.5), goal(8.0, 1.5);
  for (int warm = 0; warm < 2; ++warm) {  // buffers grow to the largest call once
    ASSERT_TRUE(planner.plan(start, goal, path, &reason, &door_blocked)) << reason;
    ASSERT_TRUE(planner.plan(start, goal, path, &reason)) << reason;
  }
  PathFollower follower;
  follower.setPath(path);
  const long before = g_allocations.load();
  ASSERT_TRUE(planner.plan(start, goal, path, &reason, &door_blocked));
  ASSERT_TRUE(planner.plan(start, goal, path, &reason));
  follower.setPath(path);
  const Carrot c = follower.update(Eigen::Vector2d(3.0, 1.4));
  const bool blocked = GlobalPlanner::blocked(path, c.segment, door_blocked, 0.35, &c.projection);
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(blocked);
}

// The occupancy-grid layer of World against brute force: ray casting against marching along
// the ray at a fine step, clearance against the distance to every cell's square; yawed
// origins; shapes and grid together; rasterize against World::clearance.
#include "kiwi_controller/world/world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

using namespace kiwi_controller::world;
using Eigen::Vector2d;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

OccupancyGrid randomGrid(std::mt19937& rng, int w, int h, double res, const Eigen::Vector3d& origin,
                         double p_occupied, double p_unknown) {
  OccupancyGrid g;
  g.width = w;
  g.height = h;
  g.resolution_m = res;
  g.origin = origin;
  g.cells.resize(static_cast<std::size_t>(w) * h);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (auto& c : g.cells) {
    const double r = u(rng);
    c = r < p_occupied ? 100 : r < p_occupied + p_unknown ? -1 : 0;
  }
  return g;
}

// The test's own frame change (map → grid cells), written out from the origin's definition.
Vector2d toCells(const OccupancyGrid& g, const Vector2d& p) {
  const double c = std::cos(g.origin.z()), s = std::sin(g.origin.z());
  const Vector2d d = p - g.origin.head<2>();
  return Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y()) / g.resolution_m;
}

bool solidAtCells(const OccupancyGrid& g, const Vector2d& q) {
  const int i = static_cast<int>(std::floor(q.x())), j = static_cast<int>(std::floor(q.y()));
  if (i < 0 || j < 0 || i >= g.width || j >= g.height) return true;
  const int v = g.cells[static_cast<std::size_t>(j) * g.width + i];
  return v < 0 || v >= 50;
}

// First marching sample inside a solid cell: the hit lies in ((k − 1) h, k h].
double marchRay(const OccupancyGrid& g, const Vector2d& o, double angle, double max_range, double step) {
  const Vector2d d(std::cos(angle), std::sin(angle));
  for (double t = 0.0; t <= max_range + step; t += step)
    if (solidAtCells(g, toCells(g, o + t * d))) return t;
  return kInf;
}

// Distance [m] from a point to cell (i, j)'s square: in cells, the gap to [i, i+1] × [j, j+1].
double squareDistance(const OccupancyGrid& g, const Vector2d& q, int i, int j) {
  const double dx = std::max({i - q.x(), 0.0, q.x() - (i + 1)});
  const double dy = std::max({j - q.y(), 0.0, q.y() - (j + 1)});
  return std::hypot(dx, dy) * g.resolution_m;
}

// Signed distance by brute force: to the nearest solid square or the grid's edge from a free
// point; minus the distance to the nearest free square from a solid one (or from outside).
double bruteClearance(const OccupancyGrid& g, const Vector2d& p) {
  const Vector2d q = toCells(g, p);
  const bool solid = solidAtCells(g, q);
  double best = solid ? kInf : std::min({q.x(), g.width - q.x(), q.y(), g.height - q.y()}) * g.resolution_m;
  for (int j = 0; j < g.height; ++j)
    for (int i = 0; i < g.width; ++i)
      if (solidAtCells(g, Vector2d(i + 0.5, j + 0.5)) != solid) best = std::min(best, squareDistance(g, q, i, j));
  return solid ? -best : best;
}

Vector2d randomPointIn(std::mt19937& rng, const OccupancyGrid& g, double pad_cells) {
  std::uniform_real_distribution<double> ux(-pad_cells, g.width + pad_cells), uy(-pad_cells, g.height + pad_cells);
  const Vector2d q(ux(rng), uy(rng));
  const double c = std::cos(g.origin.z()), s = std::sin(g.origin.z());
  const Vector2d d = q * g.resolution_m;
  return g.origin.head<2>() + Vector2d(c * d.x() - s * d.y(), s * d.x() + c * d.y());
}

}  // namespace

TEST(GridWorld, CastRayMatchesMarchingOnRandomMaps) {
  std::mt19937 rng(7);
  const double step = 1e-4;  // [m]
  int hits = 0, misses = 0, rays = 0;
  for (int m = 0; m < 6; ++m) {
    std::uniform_real_distribution<double> yaw(-M_PI, M_PI);
    const Eigen::Vector3d origin(-1.3 + 0.4 * m, 0.7 - 0.3 * m, m == 0 ? 0.0 : yaw(rng));
    const double density = m < 3 ? 0.15 : 0.04;
    const OccupancyGrid g = randomGrid(rng, 30 + 5 * m, 20 + 3 * m, 0.1, origin, density, 0.5 * density);
    World w;
    w.setGrid(g);
    std::uniform_real_distribution<double> angle(-M_PI, M_PI);
    for (int k = 0; k < 60; ++k, ++rays) {
      const Vector2d o = randomPointIn(rng, g, 0.0);
      const double a = angle(rng);
      const double max_range = 2.5;
      const double grid = w.castRay(o, a, max_range);
      const double brute = marchRay(g, o, a, max_range, step);
      if (solidAtCells(g, toCells(g, o))) {
        EXPECT_EQ(grid, 0.0);
        continue;
      }
      if (std::isinf(brute) || brute > max_range) {
        // Marching found nothing within range (or only in its last step past it).
        EXPECT_TRUE(std::isinf(grid) || grid > max_range - step) << "map " << m << " ray " << k << ": " << grid;
        ++misses;
        continue;
      }
      if (std::isinf(grid)) {
        EXPECT_GT(brute, max_range - step) << "map " << m << " ray " << k;
        continue;
      }
      ++hits;
      EXPECT_LE(grid, brute + 1e-9) << "map " << m << " ray " << k;
      EXPECT_GT(grid, brute - step - 1e-9) << "map " << m << " ray " << k;
    }
  }
  EXPECT_GT(hits, 200);
  EXPECT_GT(misses, 5);
  EXPECT_EQ(rays, 360);
}

TEST(GridWorld, CastRayExactOnAKnownCell) {
  // One occupied cell (5, 2) in a free 10 × 5 grid of 0.2 m at origin (1, 1), yaw 0: a ray
  // along +x at y = 1.5 (cell row 2) from x = 1.1 meets the cell's left face x = 2.0.
  OccupancyGrid g;
  g.width = 10;
  g.height = 5;
  g.resolution_m = 0.2;
  g.origin = Eigen::Vector3d(1.0, 1.0, 0.0);
  g.cells.assign(50, 0);
  g.at(5, 2) = 100;
  World w;
  w.setGrid(g);
  EXPECT_NEAR(w.castRay({1.1, 1.5}, 0.0, 10.0), 0.9, 1e-12);
  // Along −x it reaches the map's edge x = 1.0.
  EXPECT_NEAR(w.castRay({1.1, 1.5}, M_PI, 10.0), 0.1, 1e-12);
  EXPECT_EQ(w.castRay({1.1, 1.5}, 0.0, 0.8), kInf);  // beyond max range
  // Up at 45° from (1.1, 1.1): the top edge y = 2.0 at 0.9·√2, above the cell (x 2.0–2.2, y 1.4–1.6).
  EXPECT_NEAR(w.castRay({1.1, 1.1}, M_PI / 4, 10.0), 0.9 * std::sqrt(2.0), 1e-12);
  EXPECT_EQ(w.castRay({2.1, 1.5}, 1.0, 10.0), 0.0);   // inside the occupied cell
  EXPECT_EQ(w.castRay({0.5, 1.5}, 0.0, 10.0), 0.0);   // outside the map: solid
}

TEST(GridWorld, YawedOriginIsHonoured) {
  // Yaw 30°: the occupied cell (3, 1) of 0.5 m has its centre at origin + R(30°)·(1.75, 0.75).
  OccupancyGrid g;
  g.width = 8;
  g.height = 4;
  g.resolution_m = 0.5;
  g.origin = Eigen::Vector3d(2.0, -1.0, M_PI / 6);
  g.cells.assign(32, 0);
  g.at(3, 1) = 100;
  World w;
  w.setGrid(g);
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  auto toMap = [&](double u, double v) { return Vector2d(2.0 + c * u - s * v, -1.0 + s * u + c * v); };
  // In grid metres (u, v) the cell is [1.5, 2.0] × [0.5, 1.0], the grid [0, 4] × [0, 2].
  // From (0.5, 0.75) along the grid's +u (map angle 30°): the cell's face u = 1.5.
  EXPECT_NEAR(w.castRay(toMap(0.5, 0.75), M_PI / 6, 10.0), 1.0, 1e-12);
  // (2.5, 1.8): the cell's corner (2.0, 1.0) is √0.89 away, the grid's top edge 0.2.
  EXPECT_NEAR(w.clearance(toMap(2.5, 1.8)), 0.2, 1e-12);
  // (2.3, 1.2): the corner √(0.09 + 0.04) away, every edge farther.
  EXPECT_NEAR(w.clearance(toMap(2.3, 1.2)), std::sqrt(0.13), 1e-12);
  EXPECT_NEAR(w.clearance(toMap(1.75, 0.75)), -0.25, 1e-12);  // the cell's centre
  EXPECT_TRUE(w.collides(toMap(2.3, 1.2), 0.37));
  EXPECT_FALSE(w.collides(toMap(2.3, 1.2), 0.35));
}

TEST(GridWorld, ClearanceMatchesBruteForceOverAllCells) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> yaw(-M_PI, M_PI);
  int points = 0, negative = 0, edge_limited = 0;
  for (int m = 0; m < 8; ++m) {
    const double density = m < 2 ? 0.2 : m < 5 ? 0.03 : 0.005;
    const Eigen::Vector3d origin(0.5 * m - 2.0, 1.0 - 0.25 * m, m % 3 == 0 ? 0.0 : yaw(rng));
    const OccupancyGrid g = randomGrid(rng, 25 + 4 * m, 18 + 2 * m, 0.05 + 0.01 * m, origin, density, density);
    World w;
    w.setGrid(g);
    for (int k = 0; k < 150; ++k, ++points) {
      const Vector2d p = randomPointIn(rng, g, 2.0);
      const double brute = bruteClearance(g, p);
      const double grid = w.clearance(p);
      EXPECT_NEAR(grid, brute, 1e-9) << "map " << m << " point " << k << " (" << p.transpose() << ")";
      negative += brute < 0.0;
      const Vector2d q = toCells(g, p);
      edge_limited += brute > 0.0 && std::abs(brute - std::min({q.x(), g.width - q.x(), q.y(), g.height - q.y()}) *
                                                           g.resolution_m) < 1e-12;
    }
  }
  EXPECT_EQ(points, 1200);
  EXPECT_GT(negative, 200);     // inside solid cells and outside the map
  EXPECT_GT(edge_limited, 20);  // sparse maps: the map's edge is the nearest solid
}

TEST(GridWorld, AllFreeAndAllSolidGrids) {
  OccupancyGrid g;
  g.width = 10;
  g.height = 4;
  g.resolution_m = 0.1;
  g.cells.assign(40, 0);
  World w;
  w.setGrid(g);
  EXPECT_NEAR(w.clearance({0.5, 0.1}), 0.1, 1e-12);    // the bottom edge
  EXPECT_NEAR(w.clearance({0.5, -0.3}), -0.3, 1e-12);  // outside, 0.3 m from the free cells
  EXPECT_NEAR(w.clearance({-0.3, -0.4}), -0.5, 1e-12);
  g.cells.assign(40, -1);
  w.setGrid(g);
  EXPECT_EQ(w.clearance({0.5, 0.2}), -kInf);
  EXPECT_EQ(w.castRay({0.5, 0.2}, 0.0, 5.0), 0.0);
  // The solid_from threshold: 60 is free below solid_from = 70, solid at the default 50.
  g.cells.assign(40, 60);
  w.setGrid(g, 70);
  EXPECT_NEAR(w.clearance({0.5, 0.2}), 0.2, 1e-12);
  w.setGrid(g);
  EXPECT_LT(w.clearance({0.5, 0.2}), 0.0);
  w.clearGrid();
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(w.clearance({0.5, 0.2}), kInf);
}

TEST(GridWorld, ShapesAndGridTogetherTakeTheNearer) {
  OccupancyGrid g;
  g.width = 40;
  g.height = 40;
  g.resolution_m = 0.1;
  g.origin = Eigen::Vector3d(-2.0, -2.0, 0.0);
  g.cells.assign(1600, 0);
  for (int j = 0; j < 40; ++j) g.at(30, j) = 100;  // a wall x ∈ [1.0, 1.1]
  World w;
  w.addCircle({-1.0, 0.0}, 0.2);
  w.setGrid(g);
  EXPECT_NEAR(w.castRay({0.0, 0.0}, 0.0, 10.0), 1.0, 1e-12);   // the grid's wall
  EXPECT_NEAR(w.castRay({0.0, 0.0}, M_PI, 10.0), 0.8, 1e-12);  // the circle
  EXPECT_NEAR(w.clearance({0.0, 0.0}), 0.8, 1e-12);
  EXPECT_NEAR(w.clearance({0.6, 0.0}), 0.4, 1e-12);
  const World copy = w;  // copies share the grid
  EXPECT_NEAR(copy.clearance({0.6, 0.0}), 0.4, 1e-12);
  ASSERT_NE(copy.grid(), nullptr);
  EXPECT_TRUE(copy.gridCellSolid(30, 5));
  EXPECT_FALSE(copy.gridCellSolid(29, 5));
  EXPECT_TRUE(copy.gridCellSolid(-1, 5));
  Vector2d lo, hi;
  ASSERT_TRUE(w.bounds(lo, hi));
  EXPECT_NEAR(lo.x(), -2.0, 1e-12);
  EXPECT_NEAR(hi.y(), 2.0, 1e-12);
}

TEST(Rasterize, AlignedBoxGivesExactlyItsCells) {
  World w;
  w.addBox({0.5, 0.25}, {1.0, 0.5}, 0.0);  // [0, 1] × [0, 0.5]: 10 × 5 cells of 0.1 m
  OccupancyGrid g;
  rasterize(w, 0.1, 0.0, g);
  int occupied = 0;
  for (auto c : g.cells) occupied += c == 100;
  EXPECT_EQ(occupied, 50);  // faces on grid lines do not spill into the next cells
  int cx, cy;
  ASSERT_TRUE(g.cellOf({0.05, 0.05}, cx, cy));
  EXPECT_EQ(g.at(cx, cy), 100);
  ASSERT_TRUE(g.cellOf({-0.05, 0.05}, cx, cy));
  EXPECT_EQ(g.at(cx, cy), 0);
  // An ideal line on a grid line occupies the cells on both sides.
  World line;
  line.addSegment({0.0, 0.0}, {1.0, 0.0});
  rasterize(line, 0.1, 0.0, g);
  occupied = 0;
  for (auto c : g.cells) occupied += c == 100;
  EXPECT_EQ(occupied, 2 * 12);  // x ∈ [−0.1, 1.1] touches 12 columns, rows either side
}

// Each cell against World::clearance at its centre c: the square holds the disk of radius
// res/2 and lies in the disk of res·√2/2, so clearance(c) ≤ margin + res/2 means occupied and
// clearance(c) > margin + res·√2/2 means free; in between, dense samples of the square decide
// (a sample deeper than the margin: occupied; all samples farther than margin + their spacing: free).
TEST(Rasterize, MatchesWorldClearance) {
  World w;
  w.addBox({1.0, 1.0}, {1.2, 0.5}, 0.4);
  w.addBox({-1.0, 0.3}, {0.3, 0.9}, -1.1);
  w.addCircle({0.2, -1.0}, 0.33);
  w.addCircle({-1.6, -1.2}, 0.12);
  w.addPolyline({{-2.0, 1.5}, {0.5, 2.2}, {2.5, 0.1}}, false, "wall", 0.1);
  for (double margin : {0.0, 0.12}) {
    const double res = 0.05;
    OccupancyGrid g;
    rasterize(w, res, margin, g);
    ASSERT_FALSE(g.empty());
    int decided = 0, sampled = 0, occupied = 0;
    for (int j = 0; j < g.height; ++j) {
      for (int i = 0; i < g.width; ++i) {
        const Vector2d c = g.cellCenter(i, j);
        const double d = w.clearance(c);
        const bool occ = g.at(i, j) == 100;
        occupied += occ;
        if (d <= margin + 0.5 * res - 1e-9) { EXPECT_TRUE(occ) << i << "," << j; ++decided; continue; }
        if (d > margin + res * std::sqrt(0.5) + 1e-9) { EXPECT_FALSE(occ) << i << "," << j; ++decided; continue; }
        const int n = 40;
        const double h = res / n;
        double min_d = kInf;
        for (int a = 0; a < n; ++a)
          for (int b = 0; b < n; ++b)
            min_d = std::min(min_d, w.clearance(c + Vector2d((a + 0.5) * h - 0.5 * res, (b + 0.5) * h - 0.5 * res)));
        if (min_d < margin - 1e-9) { EXPECT_TRUE(occ) << i << "," << j; ++sampled; }
        else if (min_d > margin + h * std::sqrt(0.5) + 1e-9) { EXPECT_FALSE(occ) << i << "," << j; ++sampled; }
      }
    }
    EXPECT_GT(occupied, 300) << margin;
    EXPECT_GT(sampled, 50) << margin;  // the boundary cells were really checked
    EXPECT_GT(decided, g.width * g.height - 2000) << margin;
  }
}

TEST(Rasterize, EmptyWorldGivesEmptyGrid) {
  OccupancyGrid g;
  rasterize(World(), 0.05, 0.0, g);
  EXPECT_TRUE(g.empty());
}

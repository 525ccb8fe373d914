// World ray casting, clearance and collisions against hand-computed geometry.
#include "kiwi_controller/world/world.hpp"
#include "kiwi_controller/world/world_yaml.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace kiwi_controller::world;
using Eigen::Vector2d;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

World squareRoom(double half_side_m) {
  World w;
  const double h = half_side_m;
  w.addPolyline({{-h, -h}, {h, -h}, {h, h}, {-h, h}}, true, "walls");
  return w;
}
}  // namespace

TEST(WorldRay, SegmentStraightAndOblique) {
  World w;
  w.addSegment({2.0, -1.0}, {2.0, 1.0});
  EXPECT_NEAR(w.castRay({0, 0}, 0.0, 10.0), 2.0, 1e-12);
  EXPECT_EQ(w.castRay({0, 0}, kPi / 4, 10.0), kInf);  // would meet x = 2 at y = 2, past the end
  EXPECT_NEAR(w.castRay({0, 0}, std::atan(0.25), 10.0), std::sqrt(4.25), 1e-12);  // hits (2, 0.5)
}

TEST(WorldRay, SegmentEndpointsAndMisses) {
  World w;
  w.addSegment({2.0, -1.0}, {2.0, 1.0});
  // atan(1/2) reaches the end point (2, 1) exactly: √5.
  EXPECT_NEAR(w.castRay({0, 0}, std::atan2(1.0, 2.0), 10.0), std::sqrt(5.0), 1e-12);
  EXPECT_EQ(w.castRay({0, 0}, std::atan2(1.1, 2.0), 10.0), kInf);
  EXPECT_EQ(w.castRay({0, 0}, kPi, 10.0), kInf);       // behind
  EXPECT_EQ(w.castRay({0, 0}, 0.0, 1.5), kInf);        // beyond max range
}

TEST(WorldRay, Circle) {
  World w;
  w.addCircle({5.0, 0.0}, 1.0);
  EXPECT_NEAR(w.castRay({0, 0}, 0.0, 10.0), 4.0, 1e-12);
  // Off-centre chord: x = 5 − √(1 − 0.5²).
  EXPECT_NEAR(w.castRay({0, 0.5}, 0.0, 10.0), 5.0 - std::sqrt(0.75), 1e-12);
  EXPECT_EQ(w.castRay({0, 1.01}, 0.0, 10.0), kInf);
  EXPECT_EQ(w.castRay({5.2, 0.1}, 1.0, 10.0), 0.0);  // starts inside
}

TEST(WorldRay, AxisAlignedAndRotatedBoxes) {
  World w;
  w.addBox({0.0, 3.0}, {2.0, 1.0}, 0.0);
  EXPECT_NEAR(w.castRay({0, 0}, kPi / 2, 10.0), 2.5, 1e-12);
  // Corner (1, 2.5): direction atan2(2.5, 1).
  EXPECT_NEAR(w.castRay({0, 0}, std::atan2(2.5, 1.0), 10.0), std::hypot(1.0, 2.5), 1e-12);

  World d;
  d.addBox({0.0, 3.0}, {std::sqrt(2.0), std::sqrt(2.0)}, kPi / 4);  // a diamond, corner at (0, 2)
  EXPECT_NEAR(d.castRay({0, 0}, kPi / 2, 10.0), 2.0, 1e-12);
  // From (0.5, 0) straight up: the lower-right edge x + (3 − y) = 1 at y = 2.5.
  EXPECT_NEAR(d.castRay({0.5, 0}, kPi / 2, 10.0), 2.5, 1e-12);
  EXPECT_EQ(d.castRay({0, 3}, 0.3, 10.0), 0.0);  // inside the solid
}

TEST(WorldClearance, SignedDistances) {
  World w;
  w.addCircle({0.0, 0.0}, 1.0);
  w.addBox({5.0, 0.0}, {2.0, 2.0}, 0.0);
  w.addSegment({0.0, 4.0}, {2.0, 4.0});
  EXPECT_NEAR(w.clearance({2.0, 0.0}), 1.0, 1e-12);        // circle 1.0, box 2.0
  EXPECT_NEAR(w.clearance({0.5, 0.0}), -0.5, 1e-12);       // inside the circle
  EXPECT_NEAR(w.clearance({5.0, 0.5}), -0.5, 1e-12);       // inside the box, 0.5 from its top
  EXPECT_NEAR(w.clearance({3.0, 4.5}), std::hypot(1.0, 0.5), 1e-12);  // segment end
  EXPECT_NEAR(w.clearance({1.0, 3.6}), 0.4, 1e-12);         // segment interior
}

TEST(WorldCollision, FootprintAgainstWallsAndFurniture) {
  World w = squareRoom(2.0);
  w.addBox({0.0, 0.0}, {1.6, 1.6}, 0.0);  // a table larger than the footprint
  EXPECT_FALSE(w.collides({1.4, 1.4}, 0.4));   // 0.6 from both walls, 0.6 from the table corner
  EXPECT_TRUE(w.collides({1.7, 1.0}, 0.4));    // 0.3 from the right wall
  EXPECT_TRUE(w.collides({0.0, 0.0}, 0.4));    // centre inside the table, 0.8 from its edges
  EXPECT_TRUE(w.collides({1.1, 0.0}, 0.4));    // 0.3 from the table's right edge
}

TEST(Laser, ExactRangesAndRobotHeading) {
  World w = squareRoom(2.0);
  LaserParams p;
  p.beam_count = 4;
  p.angle_min_rad = -kPi;
  p.angle_max_rad = kPi / 2;  // −π, −π/2, 0, π/2
  p.noise_stddev_m = 0.0;
  p.range_max_m = 10.0;
  ASSERT_TRUE(p.validate().empty());
  LaserSimulator laser(p);
  std::vector<float> r;
  laser.scan(w, {0.5, 0.0, 0.0}, r);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_NEAR(r[0], 2.5, 1e-6);
  EXPECT_NEAR(r[1], 2.0, 1e-6);
  EXPECT_NEAR(r[2], 1.5, 1e-6);
  EXPECT_NEAR(r[3], 2.0, 1e-6);
  laser.scan(w, {0.5, 0.0, kPi / 2}, r);  // facing +y: beam 0 (body −x) looks along world −y
  EXPECT_NEAR(r[0], 2.0, 1e-6);
  EXPECT_NEAR(r[1], 1.5, 1e-6);
  EXPECT_NEAR(r[2], 2.0, 1e-6);
  EXPECT_NEAR(r[3], 2.5, 1e-6);

  std::vector<Vector2d> pts;
  scanToPoints(p, r, pts);
  ASSERT_EQ(pts.size(), 4u);
  EXPECT_NEAR(pts[2].x(), 2.0, 1e-6);  // body +x sees the wall at world y = 2
  EXPECT_NEAR(pts[2].y(), 0.0, 1e-6);
}

TEST(Laser, NoiseIsSeededAndHasItsStddev) {
  World w = squareRoom(3.0);
  LaserParams p;
  p.beam_count = 720;
  p.noise_stddev_m = 0.02;
  p.seed = 7;
  LaserParams exact = p;
  exact.noise_stddev_m = 0.0;
  LaserSimulator a(p), b(p), c(exact);
  std::vector<float> ra, rb, rc;
  a.scan(w, {0.3, -0.2, 0.4}, ra);
  b.scan(w, {0.3, -0.2, 0.4}, rb);
  c.scan(w, {0.3, -0.2, 0.4}, rc);
  EXPECT_EQ(ra, rb);
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < p.beam_count; ++i) {
    const double e = ra[i] - rc[i];
    sum += e;
    sum2 += e * e;
  }
  const double mean = sum / p.beam_count;
  const double stddev = std::sqrt(sum2 / p.beam_count - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.003);   // 4 σ/√720 ≈ 0.003
  EXPECT_NEAR(stddev, 0.02, 0.003);
}

TEST(Laser, MissesAreInfinite) {
  World w;
  w.addSegment({1.0, -0.1}, {1.0, 0.1});
  LaserParams p;
  p.beam_count = 3;
  p.angle_min_rad = -kPi / 2;
  p.angle_max_rad = kPi / 2;
  p.noise_stddev_m = 0.01;
  LaserSimulator laser(p);
  std::vector<float> r;
  laser.scan(w, {0, 0, 0}, r);
  EXPECT_TRUE(std::isinf(r[0]));
  EXPECT_NEAR(r[1], 1.0, 0.06);
  EXPECT_TRUE(std::isinf(r[2]));
}

TEST(WorldYaml, ParsesEveryShapeAndTheLaser) {
  const char* text = R"(
world:
  obstacles:
    - {type: circle, name: bin, center: [1, 2], radius: 0.3}
    - {type: segment, from: [0, 0], to: [1, 0]}
    - {type: polyline, points: [[0, 0], [0, 1], [1, 1]], closed: true}
    - {type: box, center: [3, 3], size: [1, 2], yaw_deg: 90}
laser: {fov_deg: 270, beam_count: 271, range_max: 6, noise_stddev: 0.01, seed: 3, mount: [0.1, 0, 0]}
robot_radius: 0.35
)";
  WorldFile f;
  ASSERT_EQ(parseWorldYaml(text, "t.yaml", f), "");
  EXPECT_EQ(f.world.circles().size(), 1u);
  EXPECT_EQ(f.world.segments().size(), 1u + 3u);
  EXPECT_EQ(f.world.solids().size(), 1u);
  EXPECT_EQ(f.world.shapes().size(), 4u);
  EXPECT_EQ(f.world.shapes()[0].name, "bin");
  EXPECT_NEAR(f.laser.angle_min_rad, -135.0 * kPi / 180.0, 1e-12);
  EXPECT_NEAR(f.laser.angleIncrement(), kPi / 180.0, 1e-12);
  EXPECT_EQ(f.laser.seed, 3u);
  EXPECT_NEAR(f.robot_radius_m, 0.35, 1e-12);
  // The box is 1 × 2 turned by 90°: 2 long in x, so its left edge is at x = 2.
  EXPECT_NEAR(f.world.castRay({0, 3}, 0.0, 10.0), 2.0, 1e-9);
}

TEST(WorldYaml, RejectsBadEntriesByName) {
  WorldFile f;
  EXPECT_EQ(parseWorldYaml("world: {obstacles: [{type: hexagon}]}", "t.yaml", f),
            "t.yaml: world.obstacles.0.type: unknown `hexagon` (circle, segment, polyline, box)");
  EXPECT_EQ(parseWorldYaml("world: {obstacles: [{type: circle, center: [0, 0], radius: -1}]}", "t.yaml", f),
            "t.yaml: world.obstacles.0.radius: must be > 0");
  EXPECT_EQ(parseWorldYaml("world: {obstacles: []}\nlaser: {beam_count: 1}", "t.yaml", f),
            "t.yaml: laser.beam_count: must be >= 2 (got 1)");
  std::vector<Eigen::Vector3d> goals;
  ASSERT_EQ(parseGoalYaml("goals: [[1, 2, 90], [3, 4]]", "g.yaml", goals), "");
  ASSERT_EQ(goals.size(), 2u);
  EXPECT_NEAR(goals[0].z(), kPi / 2, 1e-12);
  EXPECT_EQ(parseGoalYaml("goals: []", "g.yaml", goals), "g.yaml: goals: needs a non-empty list");
}

TEST(WorldYaml, RefusesUnknownKeysByName) {
  // A typo must not fall back to a default: each level names the stranger and what it knows.
  WorldFile f;
  EXPECT_EQ(parseWorldYaml("world: {obstacles: []}\nrobot_radious: 0.4", "t.yaml", f),
            "t.yaml: robot_radious: unknown key (known: world, laser, robot_radius, start, goals)");
  EXPECT_EQ(parseWorldYaml("world: {obstacles: [], walls: []}", "t.yaml", f),
            "t.yaml: world.walls: unknown key (known: obstacles)");
  EXPECT_EQ(parseWorldYaml("world: {obstacles: [{type: circle, center: [0, 0], radius: 1, colour: red}]}", "t.yaml", f),
            "t.yaml: world.obstacles.0.colour: unknown key (known: type, name, thickness, center, radius)");
  EXPECT_EQ(parseWorldYaml("world: {obstacles: [{type: box, center: [0, 0], size: [1, 1], yaw: 30}]}", "t.yaml", f),
            "t.yaml: world.obstacles.0.yaw: unknown key (known: type, name, thickness, center, size, yaw_deg)");
  EXPECT_EQ(parseWorldYaml("world: {obstacles: []}\nlaser: {fov: 270}", "t.yaml", f),
            "t.yaml: laser.fov: unknown key (known: fov_deg, beam_count, range_min, range_max, noise_stddev, seed, mount)");
  std::vector<Eigen::Vector3d> goals;
  EXPECT_EQ(parseGoalYaml("goal: [[1, 2]]", "g.yaml", goals),
            "g.yaml: goal: unknown key (known: world, laser, robot_radius, start, goals)");
  // The package's own files pass.
  EXPECT_EQ(loadWorldFile(std::string(KIWI_SOURCE_DIR) + "/config/demo_world.yaml", f), "");
  EXPECT_EQ(loadGoalFile(std::string(KIWI_SOURCE_DIR) + "/config/demo_goals.yaml", goals), "");
  EXPECT_EQ(loadGoalFile(std::string(KIWI_SOURCE_DIR) + "/test/planners/stack_goals.yaml", goals), "");
}

TEST(WorldRay, ThickSegmentIsSeenEndOn) {
  World thin, thick;
  thin.addSegment({1.0, 0.0}, {3.0, 0.0});
  thick.addSegment({1.0, 0.0}, {3.0, 0.0}, "wall", 0.1);
  // Along the line from behind its end: an ideal line is met end-on at its end point; a
  // parallel ray 1 cm off passes it, while a 0.1 m wall stops it at its end cap.
  EXPECT_NEAR(thin.castRay({4.0, 0.0}, 3.14159265358979, 10.0), 1.0, 1e-12);
  EXPECT_EQ(thin.castRay({4.0, 0.01}, 3.14159265358979, 10.0), kInf);
  EXPECT_NEAR(thick.castRay({4.0, 0.01}, 3.14159265358979, 10.0), 0.95, 1e-12);
  EXPECT_NEAR(thick.castRay({2.0, 1.0}, -3.14159265358979 / 2, 10.0), 0.95, 1e-12);
  EXPECT_NEAR(thick.clearance({2.0, 0.5}), 0.45, 1e-12);
}

// Obstacle memory: a point seen once stays (and is reported correctly in base_link) while it is
// in a 270° laser's blind sector; beams that pass through it clear it, beams that end before it
// do not; +inf clears up to range_max; expiry, dedupe, the max_points bound, footprint
// clearing; and a robot turning in a simulated world keeps only points on obstacle surfaces.
#include "kiwi_controller/planners/obstacle_memory.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>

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

namespace {

constexpr double kPi = 3.14159265358979323846;
const float kInfRange = std::numeric_limits<float>::infinity();
const float kNaN = std::numeric_limits<float>::quiet_NaN();

world::LaserParams laser270() {
  world::LaserParams l;
  l.angle_min_rad = -0.75 * kPi;
  l.angle_max_rad = 0.75 * kPi;
  l.beam_count = 541;  // 0.5°
  l.range_min_m = 0.05;
  l.range_max_m = 8.0;
  l.noise_stddev_m = 0.0;
  l.mount_xy_m = Eigen::Vector2d(0.1, 0.05);
  l.mount_yaw_rad = 0.1;
  return l;
}

world::LaserParams laser360() {
  world::LaserParams l = laser270();
  l.angle_min_rad = -kPi;
  l.angle_max_rad = kPi * (1.0 - 2.0 / 720.0);
  l.beam_count = 720;
  return l;
}

/// Where beam k at range r lands in odom, computed by hand from the mount.
Eigen::Vector2d hitOdom(const Pose2& pose, const world::LaserParams& l, int k, double r) {
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const Eigen::Vector2d origin(pose.x() + c * l.mount_xy_m.x() - s * l.mount_xy_m.y(),
                               pose.y() + s * l.mount_xy_m.x() + c * l.mount_xy_m.y());
  const double a = pose.z() + l.mount_yaw_rad + l.angle_min_rad + k * (l.angle_max_rad - l.angle_min_rad) / (l.beam_count - 1);
  return origin + r * Eigen::Vector2d(std::cos(a), std::sin(a));
}

std::vector<float> singleHit(const world::LaserParams& l, int k, float r, float others = kInfRange) {
  std::vector<float> ranges(l.beam_count, others);
  ranges[k] = r;
  return ranges;
}

std::size_t countNear(const ObstacleMemory& m, const Eigen::Vector2d& p, double radius) {
  std::size_t n = 0;
  for (const auto& q : m.points()) n += (q.odom - p).norm() < radius;
  return n;
}

}  // namespace

TEST(ObstacleMemory, ValidateAndBadScansNameTheField) {
  ObstacleMemoryParams p;
  EXPECT_EQ(validate(p), "");
  p.cell_size_m = 0.0;
  EXPECT_NE(validate(p).find("cell_size_m"), std::string::npos);
  p = ObstacleMemoryParams();
  p.max_points = 0;
  EXPECT_NE(validate(p).find("max_points"), std::string::npos);
  p = ObstacleMemoryParams();
  p.persistence_s = -1.0;
  EXPECT_NE(validate(p).find("persistence_s"), std::string::npos);

  ObstacleMemory m;
  const world::LaserParams l = laser270();
  EXPECT_EQ(m.addScan(0.0, Pose2(0, 0, 0), l, std::vector<float>(540, 1.0f)), "ranges: 540 values for laser.beam_count 541");
  world::LaserParams bad = l;
  bad.range_max_m = 0.01;
  EXPECT_NE(m.addScan(0.0, Pose2(0, 0, 0), bad, std::vector<float>(541, 1.0f)).find("laser.range_max"), std::string::npos);
  EXPECT_EQ(m.size(), 0u);
}

TEST(ObstacleMemory, PointInTheBlindSectorIsKeptAndReportedInBaseLink) {
  const world::LaserParams l = laser270();
  const Pose2 seen_from(1.0, 2.0, 0.3);
  const int k = 270;  // straight ahead of the laser
  ObstacleMemory memory;
  ASSERT_EQ(memory.addScan(0.0, seen_from, l, singleHit(l, k, 2.0f)), "");
  ASSERT_EQ(memory.size(), 1u);
  const Eigen::Vector2d p = hitOdom(seen_from, l, k, 2.0);
  EXPECT_LT((memory.points()[0].odom - p).norm(), 1e-6);

  // The robot turns round and moves a little: the point is now behind it, in the 90° gap.
  const Pose2 turned(1.2, 1.9, 0.3 + kPi);
  ASSERT_EQ(memory.addScan(1.0, turned, l, std::vector<float>(l.beam_count, kInfRange)), "");
  ASSERT_EQ(memory.size(), 1u);
  std::vector<Eigen::Vector2d> base;
  memory.pointsInBase(turned, 5.0, base);
  ASSERT_EQ(base.size(), 1u);
  const Eigen::Vector2d d = p - Eigen::Vector2d(turned.x(), turned.y());
  const Eigen::Vector2d expected(std::cos(turned.z()) * d.x() + std::sin(turned.z()) * d.y(),
                                 -std::sin(turned.z()) * d.x() + std::cos(turned.z()) * d.y());
  EXPECT_LT((base[0] - expected).norm(), 1e-6);
  EXPECT_LT(base[0].x(), -1.5);  // behind
  memory.pointsInBase(turned, 1.0, base);
  EXPECT_TRUE(base.empty());  // beyond max_distance_m

  // A 360° laser sees through the same place and clears it.
  ObstacleMemory full;
  const world::LaserParams l360 = laser360();
  ASSERT_EQ(full.addScan(0.0, seen_from, l360, singleHit(l360, 360, 2.0f)), "");
  ASSERT_EQ(full.size(), 1u);
  ASSERT_EQ(full.addScan(1.0, turned, l360, std::vector<float>(l360.beam_count, kInfRange)), "");
  EXPECT_EQ(full.size(), 0u);
}

TEST(ObstacleMemory, BeamsThroughThePointClearItBeamsEndingBeforeDoNot) {
  const world::LaserParams l = laser270();
  const Pose2 pose(0.0, 0.0, 0.0);
  const int k = 200;
  const Eigen::Vector2d p = hitOdom(pose, l, k, 2.0);
  struct Case {
    const char* name;
    float beam_k, beam_k1;  // the two beams around the point's bearing (k exactly, and k + 1)
    bool cleared;
  };
  const Case cases[] = {
      {"both pass through", 5.0f, 5.0f, true},
      {"both end before it", 1.5f, 1.5f, false},
      {"end within the margin", 2.05f, 2.05f, false},
      {"+inf: nothing up to range_max", kInfRange, kInfRange, true},
      {"NaN: no reading", kNaN, kNaN, false},
      {"below range_min", 0.01f, 0.01f, false},
      {"one neighbour ends before it", 5.0f, 1.0f, false},
  };
  for (const Case& c : cases) {
    ObstacleMemory m;
    ASSERT_EQ(m.addScan(0.0, pose, l, singleHit(l, k, 2.0f, kNaN)), "");
    ASSERT_EQ(m.size(), 1u);
    std::vector<float> ranges(l.beam_count, kNaN);
    ranges[k] = c.beam_k;
    ranges[k + 1] = c.beam_k1;
    ASSERT_EQ(m.addScan(0.1, pose, l, ranges), "");
    EXPECT_EQ(countNear(m, p, 0.01), c.cleared ? 0u : 1u) << c.name;
  }
  // +inf clears up to range_max minus the margin only.
  for (const double r : {7.0, 7.95}) {
    ObstacleMemory m;
    ASSERT_EQ(m.addScan(0.0, pose, l, singleHit(l, k, static_cast<float>(r), kNaN)), "");
    ASSERT_EQ(m.addScan(0.1, pose, l, std::vector<float>(l.beam_count, kInfRange)), "");
    EXPECT_EQ(m.size(), r < 7.9 ? 0u : 1u) << r;
  }
}

TEST(ObstacleMemory, ExpiresAfterPersistenceAndDedupesPerCell) {
  const world::LaserParams l = laser270();
  const Pose2 pose(0.0, 0.0, 0.0);
  ObstacleMemoryParams params;
  params.persistence_s = 10.0;
  ObstacleMemory m(params);
  ASSERT_EQ(m.addScan(100.0, pose, l, singleHit(l, 100, 3.0f, kNaN)), "");
  m.expire(109.9);
  EXPECT_EQ(m.size(), 1u);
  m.expire(110.1);
  EXPECT_EQ(m.size(), 0u);

  ASSERT_EQ(m.addScan(200.0, pose, l, singleHit(l, 100, 3.0f, kNaN)), "");
  ASSERT_EQ(m.addScan(205.0, pose, l, singleHit(l, 100, 3.001f, kNaN)), "");  // the same cell again
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m.points()[0].stamp_s, 205.0);
  m.expire(214.9);
  EXPECT_EQ(m.size(), 1u);
  m.expire(215.1);
  EXPECT_EQ(m.size(), 0u);

  // Time going back (a bag loop) forgets what was remembered.
  ASSERT_EQ(m.addScan(300.0, pose, l, singleHit(l, 100, 3.0f, kNaN)), "");
  ASSERT_EQ(m.addScan(10.0, pose, l, std::vector<float>(l.beam_count, kNaN)), "");
  EXPECT_EQ(m.size(), 0u);
}

TEST(ObstacleMemory, MaxPointsDropsTheOldestFirst) {
  const world::LaserParams l = laser270();
  ObstacleMemoryParams params;
  params.max_points = 100;
  ObstacleMemory m(params);
  // Three scans of 60 hits each, 20 m apart (beyond each other's range: no clearing).
  std::vector<float> ranges(l.beam_count, kNaN);
  for (int k = 0; k < 60; ++k) ranges[k * 9] = 1.0f;
  for (int scan = 0; scan < 3; ++scan) ASSERT_EQ(m.addScan(scan, Pose2(20.0 * scan, 0.0, 0.0), l, ranges), "");
  ASSERT_EQ(m.size(), 100u);
  EXPECT_EQ(countNear(m, {0.0, 0.0}, 2.0), 0u);
  EXPECT_EQ(countNear(m, {20.0, 0.0}, 2.0), 40u);
  EXPECT_EQ(countNear(m, {40.0, 0.0}, 2.0), 60u);
  // Of the second scan, the last 40 beams survive (inserted last).
  for (int k = 20; k < 60; ++k) EXPECT_EQ(countNear(m, hitOdom(Pose2(20.0, 0.0, 0.0), l, k * 9, 1.0), 1e-6), 1u) << k;
  for (const auto& q : m.points()) EXPECT_GE(q.stamp_s, 1.0);
}

TEST(ObstacleMemory, FootprintClearingDropsPointsUnderTheRobot) {
  const world::LaserParams l = laser270();
  ObstacleMemoryParams params;
  params.footprint_clear_radius_m = 0.35;
  ObstacleMemory m(params);
  ASSERT_EQ(m.addScan(0.0, Pose2(0.0, 0.0, 0.0), l, singleHit(l, 270, 1.0f, kNaN)), "");
  ASSERT_EQ(m.size(), 1u);
  // The robot drives onto the point's place, facing away (the point is behind the laser).
  ASSERT_EQ(m.addScan(1.0, Pose2(1.0, 0.2, kPi), l, std::vector<float>(l.beam_count, kNaN)), "");
  EXPECT_EQ(m.size(), 0u);
}

TEST(ObstacleMemory, TurningInAWorldKeepsOnlySurfacePointsAndCoversTheBlindSector) {
  world::World w;
  w.addBox(Eigen::Vector2d(2.0, 0.0), Eigen::Vector2d(0.4, 0.4), 0.0);
  w.addBox(Eigen::Vector2d(-2.0, 1.0), Eigen::Vector2d(0.6, 0.4), 0.3);
  w.addSegment(Eigen::Vector2d(-4.0, -3.0), Eigen::Vector2d(4.0, -3.0), "wall", 0.1);
  const world::LaserParams l = laser270();
  world::LaserSimulator sim(l);
  ObstacleMemory m;
  std::vector<float> ranges;
  Pose2 pose(0.0, 0.0, 0.0);
  for (int step = 0; step < 16; ++step) {
    pose = Pose2(0.05 * step, 0.0, step * kPi / 8.0);
    sim.scan(w, pose, ranges);
    ASSERT_EQ(m.addScan(0.1 * step, pose, l, ranges), "");
    for (const auto& q : m.points()) ASSERT_LT(std::abs(w.clearance(q.odom)), 1e-6);
  }
  // Every obstacle is remembered, including the ones in the current blind sector.
  std::vector<Eigen::Vector2d> base;
  m.pointsInBase(pose, 10.0, base);
  ASSERT_EQ(base.size(), m.size());
  int blind = 0;
  for (const Eigen::Vector2d& b : base) {
    const Eigen::Vector2d in_laser = b - l.mount_xy_m;
    const double bearing = std::atan2(in_laser.y(), in_laser.x()) - l.mount_yaw_rad;
    blind += std::abs(std::remainder(bearing, 2.0 * kPi)) > 0.75 * kPi;
  }
  EXPECT_GT(blind, 5);
  EXPECT_GT(countNear(m, {2.0, 0.0}, 0.3), 5u);
  EXPECT_GT(countNear(m, {-2.0, 1.0}, 0.45), 5u);
  std::printf("[ memory ] %zu points after a full turn, %d in the blind sector\n", m.size(), blind);
}

TEST(ObstacleMemory, BenchmarkFullMemory) {
  // A full memory (max_points 20000) and a 541-beam scan that hits on every beam.
  const world::LaserParams l = laser270();
  ObstacleMemory m;
  std::vector<float> ranges(l.beam_count, 3.0f);
  double stamp = 0.0;
  for (int k = 0; m.size() < 20000 && k < 200; ++k)
    ASSERT_EQ(m.addScan(stamp += 0.01, Pose2(20.0 * k, 0.0, 0.7 * k), l, ranges), "");  // out of each other's range
  ASSERT_EQ(m.size(), 20000u);
  std::vector<Eigen::Vector2d> base;
  base.reserve(20000);
  const long allocations_before = g_allocations.load();
  const auto t0 = std::chrono::steady_clock::now();
  const int scans = 50;
  // Turning on the spot at the first place: beams pass through the remembered ring there.
  for (int k = 0; k < scans; ++k) ASSERT_EQ(m.addScan(stamp += 0.01, Pose2(0.01 * k, 0.0, 0.1 * k), l, ranges), "");
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / scans;
  EXPECT_EQ(m.size(), 20000u);
  const auto t1 = std::chrono::steady_clock::now();
  m.pointsInBase(Pose2(0.0, 0.0, 0.0), 4.0, base);
  const double query_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  EXPECT_EQ(g_allocations.load() - allocations_before, 0);  // the steady state allocates nothing
  std::printf("[ memory benchmark ] 20000 points: addScan %.3f ms, pointsInBase %.3f ms (%zu within 4 m)\n", ms,
              query_ms, base.size());
}

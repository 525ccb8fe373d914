// PoseHistory: the pose at a time between, before and after the recorded ones (heading on
// the shorter arc across ±π), a full ring keeps the newest; and NavigationSession shows a
// scan from the pose it was taken at, re-expressed at the robot's pose of now.
#include "kiwi_controller/planners/navigation_session.hpp"
#include "kiwi_controller/planners/pose_history.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

TEST(PoseHistory, InterpolatesBetweenPosesAndClampsOutside) {
  PoseHistory h(8);
  Pose2 p;
  EXPECT_FALSE(h.at(0.0, p));
  h.add(1.0, Pose2(0.0, 0.0, 0.0));
  ASSERT_TRUE(h.at(5.0, p));
  EXPECT_DOUBLE_EQ(p.x(), 0.0);
  h.add(2.0, Pose2(1.0, -2.0, 0.4));
  h.add(1.5, Pose2(9.0, 9.0, 9.0));  // older than the newest: ignored
  EXPECT_EQ(h.size(), 2u);
  ASSERT_TRUE(h.at(1.25, p));
  EXPECT_NEAR(p.x(), 0.25, 1e-12);
  EXPECT_NEAR(p.y(), -0.5, 1e-12);
  EXPECT_NEAR(p.z(), 0.1, 1e-12);
  ASSERT_TRUE(h.at(0.5, p));  // before the oldest: the oldest
  EXPECT_NEAR(p.y(), 0.0, 1e-12);
  ASSERT_TRUE(h.at(3.0, p));  // after the newest: the newest
  EXPECT_NEAR(p.y(), -2.0, 1e-12);
}

TEST(PoseHistory, HeadingTakesTheShorterArcAcrossPi) {
  PoseHistory h(4);
  h.add(0.0, Pose2(0.0, 0.0, 3.0));
  h.add(1.0, Pose2(0.0, 0.0, -3.0));  // +0.283 rad across π, not −6 rad
  Pose2 p;
  ASSERT_TRUE(h.at(0.5, p));
  EXPECT_NEAR(std::cos(p.z()), std::cos(M_PI), 1e-12);
  EXPECT_NEAR(std::remainder(p.z() - M_PI, 2.0 * M_PI), 0.0, 1e-12);
}

TEST(PoseHistory, AFullRingKeepsTheNewestPoses) {
  PoseHistory h(4);
  for (int i = 0; i < 10; ++i) h.add(i, Pose2(i, 0.0, 0.0));
  EXPECT_EQ(h.size(), 4u);
  Pose2 p;
  ASSERT_TRUE(h.at(0.0, p));  // 0..5 overwritten: the oldest kept is t = 6
  EXPECT_NEAR(p.x(), 6.0, 1e-12);
  ASSERT_TRUE(h.at(8.5, p));
  EXPECT_NEAR(p.x(), 8.5, 1e-12);
}

TEST(PoseHistory, ReexpressMovesAPointFromOnePoseToAnother) {
  // A point 1 m ahead of a robot at the origin facing +x, seen from (0.5, 0) facing +y:
  // 0.5 m to its right.
  const Eigen::Vector2d q = reexpress(Eigen::Vector2d(1.0, 0.0), Pose2(0.0, 0.0, 0.0), Pose2(0.5, 0.0, M_PI / 2));
  EXPECT_NEAR(q.x(), 0.0, 1e-12);
  EXPECT_NEAR(q.y(), -0.5, 1e-12);
}

TEST(NavigationSession, ShowsTheScanFromTheRobotsPoseOfNow) {
  // One beam straight ahead hits a wall 2 m away; the robot has driven 0.25 m forward and
  // turned 0.1 rad since the scan. The obstacle is where the wall is, seen from now.
  NavigationParams params;
  params.use_memory = false;
  NavigationSession session(params);
  world::LaserParams laser;
  laser.angle_min_rad = 0.0;
  laser.angle_max_rad = 0.0;
  laser.beam_count = 1;
  laser.noise_stddev_m = 0.0;
  const Pose2 at_scan(1.0, 1.0, 0.0), now(1.25, 1.0, 0.1);
  ASSERT_EQ(session.addScan(10.0, at_scan, laser, {2.0f}), "");
  NavigationStep step;
  session.update(10.1, now, step);
  ASSERT_NE(step.obstacles_base, nullptr);
  ASSERT_EQ(step.obstacles_base->size(), 1u);
  const Eigen::Vector2d wall(3.0, 1.0), d = wall - now.head<2>();
  const Eigen::Vector2d expected(std::cos(0.1) * d.x() + std::sin(0.1) * d.y(), -std::sin(0.1) * d.x() + std::cos(0.1) * d.y());
  EXPECT_NEAR((*step.obstacles_base)[0].x(), expected.x(), 1e-9);  // 1.7413 m
  EXPECT_NEAR((*step.obstacles_base)[0].y(), expected.y(), 1e-9);  // −0.1747 m
  EXPECT_NEAR((*step.obstacles_base)[0].norm(), 1.75, 1e-9);
}

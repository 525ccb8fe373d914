// PoseTrail, the ground truth kept as a line (kiwi_demo_summary's sim/ground_truth_path):
// a pose per spacing travelled, bounded, the whole run kept when it thins.
#include "kiwi_controller/phase_space/pose_trail.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace kc = kiwi_controller;

namespace {
kc::TrailPose at(double x, double y, double t = 0.0) { return {x, y, 0.0, t}; }
}  // namespace

TEST(PoseTrail, KeepsAPosePerSpacingTravelled) {
  // Binary-exact numbers: 1/1024 m steps along x for 0.5 m, a pose every 1/32 m → 17 poses.
  kc::PoseTrail trail(1.0 / 32.0, 1000);
  for (int i = 0; i <= 512; ++i) trail.add(at(i / 1024.0, 0.0));
  ASSERT_EQ(trail.poses().size(), 17u);
  for (std::size_t i = 0; i < trail.poses().size(); ++i) EXPECT_EQ(trail.poses()[i].x_m, i / 32.0);
  // Standing still or jittering by 1 cm keeps nothing new.
  const std::size_t version = trail.version();
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(trail.add(at(0.5 + 0.01 * std::sin(i), 0.005)));
  EXPECT_EQ(trail.version(), version);
  // A step sideways counts by its length, not per axis (2 cm spacing).
  kc::PoseTrail two_cm(0.02, 1000);
  EXPECT_TRUE(two_cm.add(at(0.0, 0.0)));
  EXPECT_FALSE(two_cm.add(at(0.014, 0.014)));  // 1.98 cm
  EXPECT_TRUE(two_cm.add(at(0.015, 0.015)));   // 2.12 cm
  EXPECT_EQ(two_cm.poses().size(), 2u);
}

TEST(PoseTrail, ThinsToEverySecondPoseAtItsBound) {
  kc::PoseTrail trail(0.25, 10);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(trail.add(at(0.25 * i, 0.0, i)));
  ASSERT_EQ(trail.poses().size(), 10u);
  // The 11th pose: 0, 2, 4, 6, 8 stay, the spacing becomes 0.5 m, the new pose goes in.
  ASSERT_TRUE(trail.add(at(2.5, 0.0, 10)));
  ASSERT_EQ(trail.poses().size(), 6u);
  const double expected[] = {0.0, 0.5, 1.0, 1.5, 2.0, 2.5};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(trail.poses()[i].x_m, expected[i]);
  EXPECT_EQ(trail.poses()[5].stamp_s, 10.0);
  EXPECT_EQ(trail.spacing_m(), 0.5);
  EXPECT_FALSE(trail.add(at(2.75, 0.0)));  // 0.25 m < 0.5 m
  // A long run (1 km in 1 cm steps) stays within the bound, starts at the start and ends
  // within one spacing of the robot.
  for (int i = 1; i <= 100000; ++i) trail.add(at(2.5 + 0.01 * i, 0.0));
  EXPECT_LE(trail.poses().size(), 10u);
  EXPECT_EQ(trail.poses().front().x_m, 0.0);
  EXPECT_GE(trail.poses().back().x_m, 2.5 + 1000.0 - trail.spacing_m());
}

TEST(PoseTrail, BadParametersNameThemselves) {
  EXPECT_EQ(kc::PoseTrail::validate(0.02, 20000), "");
  EXPECT_EQ(kc::PoseTrail::validate(0.0, 20000).rfind("min_spacing_m:", 0), 0u);
  EXPECT_EQ(kc::PoseTrail::validate(NAN, 20000).rfind("min_spacing_m:", 0), 0u);
  EXPECT_EQ(kc::PoseTrail::validate(0.02, 3).rfind("max_poses:", 0), 0u);
}

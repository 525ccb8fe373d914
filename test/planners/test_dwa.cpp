// DWA: the window is the acceleration polytope × dt around the measured twist ∩ the
// velocity polytope, every sample lies inside it, and the planner reaches goals in a
// kinematic simulation (free world, around an obstacle) without slip or collision.
#include "kiwi_controller/planners/dwa_planner.hpp"
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/core/polytope.hpp"

#include "planners/planner_test_robot.hpp"

#include <gtest/gtest.h>

#include <random>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

namespace {

LimitsConfig phaseConfig(const RobotModel& model) {
  LimitsConfig c;
  c.mode = LimitMode::kPhaseSpace;
  c.friction = model.params.usableFriction();
  return c;
}

world::LaserParams exactLaser() {
  world::LaserParams p;
  p.beam_count = 180;
  p.angle_min_rad = -3.14159265358979;
  p.angle_max_rad = 3.14159265358979 * (1.0 - 2.0 / 180.0);
  p.noise_stddev_m = 0.0;
  return p;
}

}  // namespace

TEST(DwaWindow, EverySampleLiesInsideTheDirectionDependentWindow) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  DwaParams params;
  DwaPlanner dwa(params);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  HalfSpaceSet vel;
  buildVelocitySpace(model, vel);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    // A measured twist well inside φ_v (60 % of the reserve in a random direction).
    Twist dir(u(rng), u(rng), 2.0 * u(rng));
    const Twist qm = 0.6 * castRay(vel, dir).scale * dir;
    PlannerLimits limits;
    provider.update(qm, limits);
    std::vector<Eigen::Vector2d> no_points;
    DwaInput in;
    in.pose = Pose2(0, 0, 0);
    in.goal_xy = Eigen::Vector2d(3.0 * u(rng), 3.0 * u(rng));
    in.limits = &limits;
    in.obstacles_base = &no_points;
    DwaResult result;
    std::vector<DwaSample> samples;
    dwa.plan(in, result, &samples);
    ASSERT_FALSE(result.window_empty);
    ASSERT_GT(result.samples_inside, 20);
    for (const DwaSample& s : samples) {
      const Twist rate = (s.twist - qm) / params.control_period_s;
      EXPECT_LE(limits.acceleration_space.violation(rate), 1e-6) << "trial " << trial;
      EXPECT_LE(limits.velocity_space.violation(s.twist), 1e-9) << "trial " << trial;
      ++checked;
    }
    const Twist rate = (result.command - qm) / params.control_period_s;
    EXPECT_LE(limits.acceleration_space.violation(rate), 1e-6);
    EXPECT_LE(limits.velocity_space.violation(result.command), 1e-9);
  }
  EXPECT_GT(checked, 40 * 20);
}

TEST(DwaWindow, IsNotAnAxisAlignedBox) {
  // At rest the window is dt·φ_a: its volume is well below that of its bounding box, and a
  // box corner lies outside (an axis-aligned window would command it).
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  PlannerLimits limits;
  provider.update(Twist::Zero(), limits);
  HalfSpaceSet window;
  DwaPlanner::buildWindow(limits, 0.1, window);
  const Polytope poly = buildPolytope(window);
  ASSERT_TRUE(poly.bounded);
  Eigen::Vector3d lo = poly.vertices[0], hi = lo;
  for (const auto& v : poly.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const double box_volume = (hi - lo).prod();
  EXPECT_LT(poly.volume, 0.6 * box_volume);
  EXPECT_FALSE(window.contains(hi));
  EXPECT_FALSE(window.contains(lo));
  // Direction dependence: the linear rate reserve differs by more than 10 % between directions.
  double a_min = 1e9, a_max = 0.0;
  for (int k = 0; k < 72; ++k) {
    const double a = linearReserveAtAngular(limits.acceleration_space, k * 3.14159265358979 / 36.0, 0.0);
    a_min = std::min(a_min, a);
    a_max = std::max(a_max, a);
  }
  EXPECT_GT(a_max, 1.1 * a_min);
}

TEST(DwaEpisode, ReachesAGoalInAFreeWorldWithoutSlip) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  world::World empty;
  world::LaserSimulator laser(exactLaser());
  DwaParams params;
  DwaPlanner dwa(params);
  EpisodeConfig cfg;
  const EpisodeResult r = runEpisode(model, provider, empty, laser, cfg, Pose2(0, 0, 0),
                                     {Pose2(3.0, 1.0, 0.0)}, dwaPlannerStep(dwa), params.goal_tolerance_m);
  EXPECT_EQ(r.goals_reached, 1) << r.failure;
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.slip_time_s, 0.0);
  EXPECT_EQ(r.unsafe_time_s, 0.0);
  EXPECT_EQ(r.outside_velocity_time_s, 0.0);
  // 3.16 m at ≤ 1.33 m/s with ramps: between 3 s and 9 s.
  EXPECT_GT(r.time_s, 3.0);
  EXPECT_LT(r.time_s, 9.0);
  EXPECT_LE(r.peak_rim_speed_mps, 1.0 + 1e-9);
}

TEST(DwaEpisode, GoesAroundAnObstacle) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  world::World w;
  w.addCircle({2.0, 0.0}, 0.5, "pillar");
  world::LaserSimulator laser(exactLaser());
  DwaParams params;
  DwaPlanner dwa(params);
  EpisodeConfig cfg;
  const EpisodeResult r = runEpisode(model, provider, w, laser, cfg, Pose2(0, 0, 0),
                                     {Pose2(4.0, 0.0, 0.0)}, dwaPlannerStep(dwa), params.goal_tolerance_m);
  EXPECT_EQ(r.goals_reached, 1) << r.failure;
  EXPECT_EQ(r.collisions, 0);
  EXPECT_GT(r.min_clearance_m, 0.0);
  EXPECT_EQ(r.slip_time_s, 0.0);
  // The detour around a 1 m pillar is longer than the 4 m straight line.
  EXPECT_GT(r.distance_m, 4.0);
  EXPECT_LT(r.time_s, 15.0);
}

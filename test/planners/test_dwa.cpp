// DWA: the window is the acceleration polytope × dt around the measured twist ∩ the
// velocity polytope, every sample lies inside it, and the planner reaches goals in a
// kinematic simulation (free world, around an obstacle) without slip or collision.
#include "kiwi_controller/planners/dwa_planner.hpp"
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/planners/navigation_session.hpp"
#include "kiwi_controller/core/polytope.hpp"
#include "kiwi_controller/world/world_source.hpp"

#include "planners/planner_test_robot.hpp"

#include <Eigen/Geometry>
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

TEST(DwaBraking, NothingAdmissibleBrakesAlongTheArc) {
  // Driving at 1 m/s, turning, with a wall 0.3 m ahead of the footprint: no sample keeps the
  // margin, and the command is the measured twist scaled down (same arc), its rate on φ_a's
  // boundary — not the window's slowest twist, which turns the velocity.
  const RobotModel model = kiwi_test::buildOrDie([] {
    FlatConfig flat;
    EXPECT_EQ(loadYamlFlatConfig(kiwi_test::sourcePath("config/tall_offset_robot.yaml"), flat), "");
    return parseRobotConfig(flat).params;
  }());
  const LimitsProvider provider(model, phaseConfig(model));
  const Twist qm(-1.0, -0.2, -0.5);
  PlannerLimits limits;
  provider.update(qm, limits);
  std::vector<Eigen::Vector2d> wall;
  for (int k = -40; k <= 40; ++k) wall.emplace_back(-0.65, 0.02 * k);
  DwaParams params;
  params.robot_radius_m = 0.35;
  DwaPlanner dwa(params);
  DwaInput in;
  in.goal_xy = Eigen::Vector2d(-5.0, 0.0);
  in.limits = &limits;
  in.obstacles_base = &wall;
  in.final_goal = false;
  DwaResult result;
  dwa.plan(in, result);
  ASSERT_FALSE(result.window_empty);
  EXPECT_EQ(result.samples_admissible, 0);
  EXPECT_TRUE(result.braking);
  const Twist expected = DwaPlanner::brakingTwist(limits, params.control_period_s);
  EXPECT_LT((result.command - expected).norm(), 1e-12);
  // Parallel to q_m and slower.
  EXPECT_LT(result.command.cross(qm).norm(), 1e-9);
  EXPECT_LT(result.command.norm(), qm.norm() - 1e-3);
  // Its rate lies on φ_a's boundary (the hardest brake along −q_m).
  const Twist rate = (result.command - qm) / params.control_period_s;
  EXPECT_LE(limits.acceleration_space.violation(rate), 1e-9);
  EXPECT_GT(limits.acceleration_space.violation(1.01 * rate), 0.0);
}

namespace {

// The navigation session's parameters as kiwi_planner_bench sets them for a robot of `radius`.
NavigationParams benchNavigationParams(double radius, const world::LaserParams& lp) {
  NavigationParams nav_params;
  nav_params.global.robot_radius_m = globalPathRadius(radius, DwaParams().safety_margin_m);
  nav_params.global.inflation_radius_m = std::max(nav_params.global.inflation_radius_m, radius + 0.25);
  nav_params.obstacle_range_m = lp.range_max_m;
  return nav_params;
}

// An episode of the bench: true friction the model's, the limits' its usable one, 60 s a goal.
EpisodeConfig benchEpisodeConfig(const RobotModel& model, double radius, NavigationSession& nav) {
  EpisodeConfig cfg;
  cfg.robot_radius_m = radius;
  cfg.true_friction = model.params.friction_coefficient;
  cfg.safe_friction = model.params.usableFriction();
  cfg.goal_timeout_s = 60.0;
  cfg.navigation = &nav;
  return cfg;
}

}  // namespace

TEST(DwaEpisode, TallRobotBacksIntoTheWarehouseBlindSectorWithoutCollision) {
  // A case of kiwi_planner_bench (warehouse map, taller robot, 270° laser, seed 3, sequence
  // 14): after the first goal the path turns back west and the robot reverses at 1.3 m/s,
  // its blind sector ahead, past a shelving row's corner. With the window's slowest twist as
  // the emergency command it hit the corner (clearance −0.014 m); braking along the arc
  // keeps it clear.
  FlatConfig flat;
  ASSERT_EQ(loadYamlFlatConfig(kiwi_test::sourcePath("config/tall_offset_robot.yaml"), flat), "");
  const RobotModel model = kiwi_test::buildOrDie(parseRobotConfig(flat).params);
  world::LoadedWorld loaded;
  ASSERT_EQ(world::loadWorldOrMap(kiwi_test::sourcePath("worlds/warehouse.yaml"), loaded), "");
  const double radius = loaded.file.robot_radius_m;
  world::LaserParams lp = loaded.file.laser;
  ASSERT_EQ(world::setLaserFieldOfView(lp, 270.0, world::kMapLaserIncrementDeg), "");
  lp.seed = 17;  // the bench's seed + sequence
  world::LaserSimulator laser(lp);
  NavigationSession nav(benchNavigationParams(radius, lp));
  ASSERT_EQ(nav.setMap(loaded.map), "");
  const LimitsProvider provider(model, phaseConfig(model));
  const EpisodeConfig cfg = benchEpisodeConfig(model, radius, nav);
  DwaParams params;
  params.robot_radius_m = radius;
  DwaPlanner dwa(params);
  const EpisodeResult r = runEpisode(model, provider, loaded.file.world, laser, cfg, Pose2(6.8424461483603594, 5.1722021010495922, 0.0),
                                     {Pose2(12.781586447852394, 5.842573799632989, 0.0),
                                      Pose2(5.4648704639298327, -5.951166517138879, 0.0)}, dwaPlannerStep(dwa),
                                     params.goal_tolerance_m);
  EXPECT_EQ(r.goals_reached, 2) << r.failure;
  EXPECT_EQ(r.collisions, 0) << "first at (" << r.first_collision_pose.x() << ", " << r.first_collision_pose.y() << ")";
  EXPECT_GT(r.min_clearance_m, 0.0);
  EXPECT_EQ(r.slip_time_s, 0.0);
}

TEST(DwaEpisode, CrawlsThroughAGapNarrowerThanTheFullMargin) {
  // A 0.85 m gap between two boxes, the 0.35 m footprint: 0.075 m each side, less than the
  // 0.08 m margin at speed but more than the global path's 0.03 m slack (the warehouse's gap
  // between the office wall and the first shelving row). The margin that grows with speed
  // lets the robot through slowly; the fixed full margin stops it at the gap's mouth.
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  world::World w;
  w.addBox({1.0, 0.425 + 0.5}, {1.0, 1.0}, 0.0, "north");
  w.addBox({1.0, -0.425 - 0.5}, {1.0, 1.0}, 0.0, "south");
  EpisodeConfig cfg;
  cfg.robot_radius_m = 0.35;
  cfg.goal_timeout_s = 30.0;
  for (const bool crawl : {true, false}) {
    SCOPED_TRACE(crawl ? "crawl margin 0.03 m" : "fixed margin 0.08 m");
    world::LaserSimulator laser(exactLaser());
    DwaParams params;
    params.robot_radius_m = 0.35;
    if (!crawl) params.crawl_margin_m = params.safety_margin_m;
    DwaPlanner dwa(params);
    const EpisodeResult r = runEpisode(model, provider, w, laser, cfg, Pose2(-1.0, 0.0, 0.0), {Pose2(3.0, 0.0, 0.0)},
                                       dwaPlannerStep(dwa), params.goal_tolerance_m);
    EXPECT_EQ(r.collisions, 0);
    if (crawl) {
      EXPECT_EQ(r.goals_reached, 1) << r.failure;
      EXPECT_GT(r.min_clearance_m, 0.0);
      EXPECT_LT(r.min_clearance_m, 0.08);  // it did go through the narrow part
    } else {
      EXPECT_EQ(r.goals_reached, 0);
      EXPECT_GE(r.min_clearance_m, 0.075);  // it never entered the gap
    }
  }
}

TEST(DwaEpisode, MazeTurnOvershotBehindAWallFindsItsWayBack) {
  // A case of kiwi_planner_bench (maze, Ethon, 270° laser, seed 1, sequence 0): on goal 0 the
  // robot comes south at 1 m/s where the path turns west round the end of the wall at
  // x = 3.25, overshoots into the dead end east of that wall and, slow there, slides along it
  // until its projection onto the path passes to the path's leg on the wall's far side: the
  // carrot is then behind the wall, every sample that approaches it runs into the wall, and
  // the robot stays (timeout). With the carrot kept in sight (and a replan from the robot when
  // nothing of the path is in sight) it backs out round the wall's end and reaches every goal.
  const RobotModel model = kiwi_test::ethonModel();
  world::LoadedWorld loaded;
  ASSERT_EQ(world::loadWorldOrMap(kiwi_test::sourcePath("worlds/maze.yaml"), loaded), "");
  const double radius = loaded.file.robot_radius_m;
  const LimitsProvider provider(model, phaseConfig(model));
  const Pose2 start(8.9687301457849475, 0.13640385633457697, 0.0);
  const std::vector<Pose2> goals{Pose2(0.96315641544865338, 0.86265386773148878, 0.0),
                                 Pose2(1.3750324697801704, 9.0140159391220269, 0.0),
                                 Pose2(1.0063101883383259, 0.18933234859499715, 0.0)};
  for (const bool sight : {true, false}) {
    SCOPED_TRACE(sight ? "carrot kept in sight" : "carrot 1 m ahead");
    world::LaserParams lp = loaded.file.laser;
    ASSERT_EQ(world::setLaserFieldOfView(lp, 270.0, world::kMapLaserIncrementDeg), "");
    lp.seed = 1;  // the bench's seed + sequence
    world::LaserSimulator laser(lp);
    NavigationParams nav_params = benchNavigationParams(radius, lp);
    nav_params.route.carrot_in_sight = sight;
    NavigationSession nav(nav_params);
    ASSERT_EQ(nav.setMap(loaded.map), "");
    const EpisodeConfig cfg = benchEpisodeConfig(model, radius, nav);
    DwaParams params;
    params.robot_radius_m = radius;
    DwaPlanner dwa(params);
    const EpisodeResult r = runEpisode(model, provider, loaded.file.world, laser, cfg, start, goals,
                                       dwaPlannerStep(dwa), params.goal_tolerance_m);
    EXPECT_EQ(r.collisions, 0) << "first at (" << r.first_collision_pose.x() << ", " << r.first_collision_pose.y() << ")";
    EXPECT_GT(r.min_clearance_m, 0.0);
    EXPECT_EQ(r.slip_time_s, 0.0);
    if (sight) {
      EXPECT_EQ(r.goals_reached, 3) << r.failure;
      EXPECT_LT(r.time_s, 120.0);
    } else {
      EXPECT_EQ(r.goals_reached, 0);
      EXPECT_EQ(r.failure, "goal 0 not reached within 60.000000 s");
    }
  }
}

// ND (MRPT 2.5) on a simulated clock with a kinematic robot in the World, like MRPT's
// rnav_unittest: reaches goals, and every command lies inside the velocity space.
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/planners/nd_navigator.hpp"

#include "planners/planner_test_robot.hpp"

#include <gtest/gtest.h>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

namespace {
world::LaserParams exactLaser() {
  world::LaserParams p;
  p.beam_count = 180;
  p.angle_min_rad = -3.14159265358979;
  p.angle_max_rad = 3.14159265358979 * (1.0 - 2.0 / 180.0);
  p.noise_stddev_m = 0.0;
  return p;
}
LimitsConfig phaseConfig(const RobotModel& model) {
  LimitsConfig c;
  c.friction = model.params.usableFriction();
  return c;
}
}  // namespace

TEST(NdLimits, ExpressionMatchesTheVelocitySpace) {
  const RobotModel model = kiwi_test::ethonModel();
  HalfSpaceSet vs;
  buildVelocitySpace(model, vs);
  NdParams p;
  const double w = 0.5;
  for (int k = -30; k <= 30; ++k) {
    const double dir = k * 3.14159265358979 / 31.0;
    const double v = ndVelocityAlongDirection(vs, dir, w, 10.0, p);
    // The command's target twist and the body directions it sweeps are inside φ_v …
    for (int j = 0; j <= p.sweep_samples; ++j) {
      const double d = dir * j / p.sweep_samples;
      EXPECT_LE(vs.violation(Twist(v * std::cos(d), v * std::sin(d), (k > 0) - (k < 0) ? ((k > 0) ? w : -w) : 0.0)), 1e-9);
    }
    // … and no more than 2 % plus the margin below the boundary at the issue direction.
    const double sign = k > 0 ? 1.0 : (k < 0 ? -1.0 : 0.0);
    EXPECT_GT(v, 0.05);
    EXPECT_LE(v, linearReserveAtAngular(vs, dir, sign * w) + 1e-9);
  }
  // At rest along +x with ω = 0 the kiwi's hexagon gives 1.0 m/s (thesis eq. 11).
  EXPECT_NEAR(ndVelocityAlongDirection(vs, 0.0, w, 10.0, p), 0.98 * 1.0, 1e-9);
}

TEST(NdNavigatorSim, ReachesAGoalInAFreeWorldInsideTheVelocitySpace) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  world::World w;
  world::LaserSimulator laser(exactLaser());
  NdParams p;
  NdPlannerStep nd(model, p);
  EpisodeConfig cfg;
  const EpisodeResult r = runEpisode(model, provider, w, laser, cfg, Pose2(0, 0, 0), {Pose2(2.5, 1.0, 0)},
                                     nd.step(), p.goal_tolerance_m + 0.05);
  EXPECT_EQ(r.goals_reached, 1) << r.failure << " status " << nd.navigator().status();
  EXPECT_EQ(r.outside_velocity_time_s, 0.0);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_LE(r.peak_rim_speed_mps, 1.0 + 1e-9);
  EXPECT_LT(r.time_s, 15.0);
  EXPECT_GT(nd.navigator().tRampMax(), p.t_ramp_min_s - 1e-12);
  // The follower keeps each period's rate inside φ_a (safe μ): no slip, not even at safe μ.
  EXPECT_EQ(r.slip_time_s, 0.0);
  EXPECT_EQ(r.unsafe_time_s, 0.0);
}

TEST(NdFollower, ScalesEachPeriodsRateIntoTheAccelerationSpace) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  HalfSpaceSet vs;
  buildVelocitySpace(model, vs);
  // From rest, 0.8 m/s sideways-forward with a 0.05 s ramp and a fast turn: 16 m/s² asked.
  HoloCommandFollower f;
  HoloCommandFollower::Command c{0.8, 0.7, 0.05, 0.5};
  Pose2 pose(0, 0, 0.3);
  Twist q = Twist::Zero();
  f.issue(c, 0.0, pose, q);
  const double dt = 0.1;
  PlannerLimits lim;
  double speed = 0.0;
  for (int k = 1; k <= 40; ++k) {
    provider.update(q, lim);
    const Twist next = f.twist(k * dt, pose, vs, &lim, dt);
    // (next − q)/dt inside φ_a(q), and next inside φ_v.
    EXPECT_LE(lim.acceleration_space.violation((next - q) / dt), 1e-9) << "period " << k;
    EXPECT_LE(vs.violation(next), 1e-9) << "period " << k;
    pose = integrateTwist(pose, next, dt);
    q = next;
    speed = q.head<2>().norm();
  }
  EXPECT_GT(f.rateScalings(), 2);    // the first periods were scaled
  EXPECT_EQ(f.rateInfeasible(), 0);
  EXPECT_NEAR(speed, 0.8, 0.02);     // and the command is still reached
}

TEST(NdNavigatorSim, GoesAroundAnObstacle) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  world::World w;
  w.addBox({2.0, 0.0}, {0.6, 1.2}, 0.0, "block");
  world::LaserSimulator laser(exactLaser());
  NdParams p;
  NdPlannerStep nd(model, p);
  EpisodeConfig cfg;
  const EpisodeResult r = runEpisode(model, provider, w, laser, cfg, Pose2(0, 0, 0), {Pose2(4.0, 0.3, 0)},
                                     nd.step(), p.goal_tolerance_m + 0.05);
  EXPECT_EQ(r.goals_reached, 1) << r.failure << " status " << nd.navigator().status();
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.outside_velocity_time_s, 0.0);
  EXPECT_GT(r.distance_m, 4.0);
}

// ND (MRPT 2.5) on a simulated clock with a kinematic robot in the World, like MRPT's
// rnav_unittest: reaches goals, and every command lies inside the velocity space.
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/planners/nd_navigator.hpp"
#include "kiwi_controller/planners/navigation_session.hpp"
#include "kiwi_controller/world/world.hpp"
#include "kiwi_controller/world/world_source.hpp"
#include "kiwi_controller/world/world_yaml.hpp"

#include "planners/planner_test_robot.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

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

// Each PTG path ramps in the time its own target needs (expr_T_ramp per direction), not the
// slowest direction's: MRPT re-issues a command every step, and each blend restarts from the
// measured twist, so a ramp of the worst direction (a reversal) made the robot approach every
// command exponentially with that time constant.
TEST(NdNavigatorSim, EachPathRampsInTheTimeItsOwnTargetNeeds) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  world::World w;
  world::LaserSimulator laser(exactLaser());
  EpisodeConfig cfg;
  double time_s[2] = {0.0, 0.0};
  for (const bool direction_ramps : {false, true}) {
    NdParams p;
    p.direction_ramps = direction_ramps;
    NdPlannerStep nd(model, p);
    const PlannerStep inner = nd.step();
    int steps_checked = 0, commands_checked = 0, on_boundary = 0;
    const PlannerStep checked = [&](const PlannerStepInput& in, PlannerStepOutput& out) {
      const double decided_before = nd.navigator().lastDecision().time_s;
      inner(in, out);
      NdNavigator& nav = nd.navigator();
      if (!in.limits) return;
      double longest = 0.0;
      for (int k = 0; k < p.num_paths; ++k) longest = std::max(longest, nav.pathRamp(k));
      if (longest <= 0.0) return;
      ++steps_checked;
      EXPECT_NEAR(longest, nav.tRampMax(), 1e-12);
      const NdDecision& d = nav.lastDecision();
      if (!d.valid || d.time_s == decided_before || d.path_index < 0) return;
      // MRPT's command carries the table's ramp for its path.
      ++commands_checked;
      EXPECT_NEAR(d.t_ramp_s, nav.pathRamp(d.path_index), 1e-12);
      const double dir = M_PI * (-1.0 + 2.0 * (d.path_index + 0.5) / p.num_paths);
      if (!direction_ramps) {
        EXPECT_NEAR(d.t_ramp_s, nav.tRampMax(), 1e-12);
        return;
      }
      // The path's own need: its target's step from q_m over the ramp on φ_a's boundary
      // (unless clamped to [t_ramp_min_s, t_ramp_cap_s]).
      const double t = d.t_ramp_s;
      const double turn = dir > 0.0 ? nav.wMax() : dir < 0.0 ? -nav.wMax() : 0.0;  // the middle path's dir is 0
      const Twist target(d.ptg_speed_mps * std::cos(dir), d.ptg_speed_mps * std::sin(dir), turn);
      EXPECT_NEAR(t, nav.rampTimeTo(target), 1e-9) << "path " << d.path_index;
      if (t > p.t_ramp_min_s + 1e-9 && t < p.t_ramp_cap_s - 1e-9) {
        const Twist rate = (target - in.limits->measured_twist) / t;
        EXPECT_NEAR(in.limits->acceleration_space.violation(rate), 0.0, 1e-9);
        ++on_boundary;
      }
    };
    const EpisodeResult r = runEpisode(model, provider, w, laser, cfg, Pose2(0, 0, 0), {Pose2(6.0, 0.0, 0)},
                                       checked, p.goal_tolerance_m + 0.05);
    std::printf("direction_ramps %d: %.1f s, %d steps, %d commands (%d on phi_a's boundary), last T_ramp_max %.2f s\n",
                direction_ramps, r.time_s, steps_checked, commands_checked, on_boundary, nd.navigator().tRampMax());
    EXPECT_EQ(r.goals_reached, 1) << r.failure;
    EXPECT_EQ(r.collisions, 0);
    EXPECT_EQ(r.slip_time_s, 0.0);
    EXPECT_EQ(r.unsafe_time_s, 0.0);
    EXPECT_GT(steps_checked, 10);
    EXPECT_GT(commands_checked, 10);
    if (direction_ramps) {
      EXPECT_GT(on_boundary, 5);
    }
    time_s[direction_ramps ? 1 : 0] = r.time_s;
  }
  // 6 m straight ahead from rest: much faster than with the slowest direction's ramp.
  EXPECT_LT(time_s[1], 0.8 * time_s[0]);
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

// ---- The follower executes MRPT's predicted path; stops brake at the braking rate --------

namespace {
// CPTG_Holo_Blend's path model in closed form (odom): the velocity blends linearly from u0
// to uf over T, then stays uf.
Eigen::Vector2d blendPosition(const Eigen::Vector2d& u0, const Eigen::Vector2d& uf, double T, double t) {
  if (t <= T) return u0 * t + (uf - u0) * (t * t / (2.0 * T));
  return (u0 + uf) * (0.5 * T) + uf * (t - T);
}
}  // namespace

TEST(NdFollower, PosesAtThePeriodEndsLieOnThePtgPath) {
  const RobotModel model = kiwi_test::ethonModel();
  HalfSpaceSet vs;
  buildVelocitySpace(model, vs);
  // Moving at 0.5 m/s along +x (heading 0.2 rad, turning), asked for 0.7 m/s at 60° left
  // of the heading over a 1.5 s ramp while turning towards it.
  const double heading = 0.2, dt = 0.1, T = 1.5;
  const Eigen::Vector2d u0(0.5, 0.0);
  const double c = std::cos(heading), s = std::sin(heading);
  Twist q(c * u0.x() + s * u0.y(), -s * u0.x() + c * u0.y(), 0.1);
  HoloCommandFollower f;
  f.issue(HoloCommandFollower::Command{0.7, 1.0472, T, 0.4}, 0.0, Pose2(0, 0, heading), q);
  const Eigen::Vector2d uf = 0.7 * Eigen::Vector2d(std::cos(heading + 1.0472), std::sin(heading + 1.0472));
  Pose2 pose(0, 0, heading);
  double worst = 0.0;
  for (int k = 0; k < 30; ++k) {
    q = f.twist(k * dt, pose, vs, nullptr, dt);
    pose = integrateTwist(pose, q, dt);
    worst = std::max(worst, (pose.head<2>() - blendPosition(u0, uf, T, (k + 1) * dt)).norm());
  }
  // The twist held over each period is the blend's mean over it (the turn within the
  // period bends it by ~1e-4 of a step): evaluated at the period's start instead, the
  // poses lag the path by half a period's blend, ~4 cm here.
  EXPECT_LT(worst, 1e-3);
  EXPECT_EQ(f.guardScalings(), 0);
}

TEST(NdNavigatorSim, StopsWithinTheBrakingDistanceWhenAskedAgainEveryStep) {
  // Obstacle data go stale at 0.8 m/s: ND asks for an emergency stop at every navigation
  // step (every 0.2 s). The robot must stop within the linear ramp's distance v·T_b/2,
  // T_b the proportional braking time at φ_a: restarting the ramp at each request (from
  // the measured twist, holding it for a period) took several times as far.
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  HalfSpaceSet vs;
  buildVelocitySpace(model, vs);
  double now = 0.0, scan_stamp = 0.0;
  Pose2 pose = Pose2::Zero();
  Twist q(0.8, 0.0, 0.0);
  NdRobotCallbacks cb;
  cb.now_s = [&] { return now; };
  cb.pose_and_twist = [&](Pose2& p, Twist& t, double& stamp) {
    p = pose;
    t = q;
    stamp = now;
    return true;
  };
  cb.obstacles = [&](std::vector<Eigen::Vector2d>& pts, double& stamp) {
    pts.assign(1, Eigen::Vector2d(20.0, 20.0));
    stamp = scan_stamp;
    return true;
  };
  NdParams p;
  NdNavigator nav(p, vs, cb);
  PlannerLimits lim;
  provider.update(q, lim);
  nav.setLimits(lim);
  // The ramp to zero from 0.8 m/s at the largest proportional rate φ_a(q) allows.
  const RayResult brake = castRay(lim.acceleration_space, -q);
  ASSERT_TRUE(brake.entered);
  const double t_brake = 1.0 / brake.scale;
  ASSERT_GT(t_brake, 0.3);
  nav.navigate(Pose2(30.0, 0.0, 0.0));
  now = 10.0;  // the scan (stamp 0) is 10 s old from now on
  double travelled = 0.0;
  for (int k = 0; k < 100 && (k < 2 || q.norm() > 1e-6); ++k, now += 0.1) {
    provider.update(q, lim);
    nav.setLimits(lim);
    if (k % 2 == 0) nav.step();
    const Twist next = nav.command();
    const Pose2 after = integrateTwist(pose, next, 0.1);
    travelled += (after.head<2>() - pose.head<2>()).norm();
    pose = after;
    q = next;
  }
  EXPECT_EQ(nav.state(), NdNavigator::State::kStaleObstacles);
  EXPECT_LT(q.norm(), 1e-6);
  // Piecewise-constant twists at the ramp's mid-period values cover exactly v·T_b/2 plus
  // the last period's rounding; φ_a changes a little with the twist as it brakes.
  EXPECT_LT(travelled, 1.1 * 0.8 * t_brake / 2.0 + 0.8 * 0.05);
  EXPECT_GT(travelled, 0.8 * t_brake / 2.0 - 0.8 * 0.05);
}

namespace {
// A robot that cannot move: its pose fixed at `pose`, at rest, one far obstacle; the clock
// is the caller's `now`. The navigator has the Ethon's limits at rest.
struct ImmobileRobot {
  ImmobileRobot(double& now, const Pose2& pose) {
    const RobotModel model = kiwi_test::ethonModel();
    const LimitsProvider provider(model, phaseConfig(model));
    HalfSpaceSet vs;
    buildVelocitySpace(model, vs);
    NdRobotCallbacks cb;
    cb.now_s = [&now] { return now; };
    cb.pose_and_twist = [&now, pose](Pose2& p, Twist& t, double& stamp) {
      p = pose;
      t = Twist::Zero();
      stamp = now;
      return true;
    };
    cb.obstacles = [&now](std::vector<Eigen::Vector2d>& pts, double& stamp) {
      pts.assign(1, Eigen::Vector2d(20.0, 20.0));
      stamp = now;
      return true;
    };
    nav = std::make_unique<NdNavigator>(NdParams(), vs, cb);
    PlannerLimits lim;
    provider.update(Twist::Zero(), lim);
    nav->setLimits(lim);
  }
  std::unique_ptr<NdNavigator> nav;
};
}  // namespace

TEST(NdNavigatorSim, NotApproachingAlarmRunsOnTheRobotsClock) {
  // A robot that cannot move (its wheels commanded, the pose never changing) and a goal in
  // free space: MRPT's "not approaching the target" alarm (30 s) must fire after 30 s of the
  // robot's clock — here a clock far from the wall's, stepped in a few milliseconds of wall
  // time. On the wall clock the alarm never fired in this test, and in a simulation slower
  // than real time it fired after less than 30 s of robot time (ND demo runs aborted).
  double now = 5000.0;
  ImmobileRobot robot(now, Pose2::Zero());
  NdNavigator& nav = *robot.nav;
  nav.navigate(Pose2(5.0, 0.0, 0.0));
  const double start = now;
  double error_after_s = -1.0;
  for (int k = 0; k < 200 && error_after_s < 0.0; ++k) {
    now += 0.2;
    nav.step();
    if (nav.state() == NdNavigator::State::kError) error_after_s = now - start;
  }
  EXPECT_GT(error_after_s, 30.0 - 1e-9) << nav.status();
  EXPECT_LE(error_after_s, 30.0 + 2 * 0.2 + 1e-9) << nav.status();
  EXPECT_NE(nav.status().find("Timeout approaching the target"), std::string::npos) << nav.status();
}

TEST(NdNavigatorSim, AStuckRobotRecoversAlongThePathThenGivesUpNamingWhy) {
  // A robot that cannot move, following a path: every stuck_time_s (8 s of its own clock)
  // a recovery along the path starts — its commands head for the path's carrot — until
  // max_recoveries (3) are used up; then the error names the cause. MRPT's own 30 s alarm
  // never comes first.
  double now = 5000.0;
  ImmobileRobot robot(now, Pose2(0.0, 0.0, M_PI / 2));  // facing +y: the path's +x is the body's −y
  NdNavigator& nav = *robot.nav;
  std::vector<Eigen::Vector2d> path;
  for (double x = 0.0; x <= 4.0 + 1e-9; x += 0.5) path.emplace_back(x, 0.0);
  nav.navigateWaypoints(path, Pose2(4.5, 0.0, 0.0));
  const double start = now;
  std::vector<double> recovery_at_s;
  double error_after_s = -1.0;
  for (int k = 0; k < 300 && error_after_s < 0.0; ++k) {
    now += 0.2;
    nav.step();
    if (nav.recoveries() > static_cast<int>(recovery_at_s.size())) {
      recovery_at_s.push_back(now - start);
      const Twist q = nav.command();  // the carrot 0.5 m ahead on the path: +x, the body's −y
      EXPECT_NEAR(std::atan2(q.y(), q.x()), -M_PI / 2, 1e-6);
      EXPECT_GT(std::hypot(q.x(), q.y()), 0.0);
      EXPECT_NE(nav.status().find("recovery " + std::to_string(recovery_at_s.size()) + "/3 along the path"),
                std::string::npos) << nav.status();
    }
    if (nav.state() == NdNavigator::State::kError) error_after_s = now - start;
  }
  ASSERT_EQ(recovery_at_s.size(), 3u) << nav.status();
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_GT(recovery_at_s[i], 8.0 * (i + 1) - 1e-9);
    EXPECT_LE(recovery_at_s[i], 8.0 * (i + 1) + 0.2 * (i + 1) + 1e-9);
  }
  EXPECT_GT(error_after_s, 32.0 - 1e-9);
  EXPECT_LE(error_after_s, 32.0 + 0.8 + 1e-9);
  EXPECT_EQ(nav.status(), "error: no progress along the path for 8 s after 3 recoveries along the path V_MAX=" +
                              nav.status().substr(nav.status().find("V_MAX=") + 6));
  EXPECT_EQ(nav.recoveriesThisGoal(), 3);
}

// ---- Waypoints ---------------------------------------------------------------------------

namespace {
// A wall across the straight line from (0, 0) to (4, 3.5): x ∈ [1.9, 2.1], y ∈ [−2.5, 2.5].
world::World wallWorld() {
  world::World w;
  w.addBox({2.0, 0.0}, {0.2, 5.0}, 0.0, "wall");
  return w;
}
// The L around its north end: up x = 0 to y = 3.5, then east to the goal, 0.5 m spacing.
std::vector<Eigen::Vector2d> lPath(double leg_y) {
  std::vector<Eigen::Vector2d> path;
  for (double y = 0.0; y < leg_y - 1e-9; y += 0.5) path.emplace_back(0.0, y);
  for (double x = 0.0; x <= 4.0 + 1e-9; x += 0.5) path.emplace_back(x, leg_y);
  return path;
}

// `nd` along `path` (its path provider) in wallWorld(), exact 360° laser, 0.35 m footprint.
EpisodeResult wallEpisode(const RobotModel& model, NdPlannerStep& nd, const std::vector<Eigen::Vector2d>& path,
                          const Pose2& start, const Pose2& goal) {
  const LimitsProvider provider(model, phaseConfig(model));
  const world::World w = wallWorld();
  world::LaserSimulator laser(exactLaser());
  nd.setPathProvider([path](const Pose2&, const Pose2&, std::vector<Eigen::Vector2d>& out) {
    out = path;
    return true;
  });
  EpisodeConfig cfg;
  cfg.robot_radius_m = 0.35;
  return runEpisode(model, provider, w, laser, cfg, start, {goal}, nd.step(), nd.navigator().params().goal_tolerance_m);
}

double distanceToPolyline(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& line) {
  double best = 1e9;
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const Eigen::Vector2d ab = line[i + 1] - line[i];
    const double u = std::clamp((p - line[i]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (line[i] + u * ab - p).norm());
  }
  return best;
}
}  // namespace

TEST(NdWaypoints, FollowsAnLShapedPathAroundAWall) {
  const RobotModel model = kiwi_test::ethonModel();
  const world::World w = wallWorld();
  const Pose2 start(0, 0, 0), goal(4.0, 3.5, 0);
  // The straight line is blocked (the footprint touches the wall on it).
  bool blocked = false;
  for (double u = 0.0; u <= 1.0; u += 0.01) blocked = blocked || w.collides(u * goal.head<2>(), 0.35);
  ASSERT_TRUE(blocked);
  NdParams p;
  p.robot_radius_m = 0.35;
  NdPlannerStep nd(model, p);
  const std::vector<Eigen::Vector2d> path = lPath(3.5);
  const EpisodeResult r = wallEpisode(model, nd, path, start, goal);
  ASSERT_EQ(r.goals_reached, 1) << r.failure << " status " << nd.navigator().status();
  EXPECT_EQ(r.collisions, 0);
  EXPECT_GE(r.min_clearance_m, 0.0);
  EXPECT_EQ(r.slip_time_s, 0.0);
  EXPECT_EQ(nd.pathsFed(), 1);
  // The sequence sent: the path minus its start (at the robot) and its end (the goal), then
  // the goal — 15 points in all; the navigation ended at the goal, the last of them.
  EXPECT_EQ(nd.navigator().waypointCount(), static_cast<int>(path.size()) - 1);
  EXPECT_EQ(nd.navigator().waypointIndex(), nd.navigator().waypointCount() - 1);
  EXPECT_EQ(nd.navigator().state(), NdNavigator::State::kReached);
  // Along the L: round the wall's north end, never far from the path (MRPT cuts corners
  // to waypoints it sees a free way to: up to ~1 m at the L's corner).
  ASSERT_EQ(r.goal_paths.size(), 1u);
  double max_y = -1e9, min_y = 1e9, worst = 0.0;
  for (const Pose2& q : r.goal_paths[0]) {
    max_y = std::max(max_y, q.y());
    min_y = std::min(min_y, q.y());
    worst = std::max(worst, distanceToPolyline(q.head<2>(), path));
  }
  EXPECT_GT(max_y, 2.5 + 0.35);
  EXPECT_GT(min_y, -0.3);
  EXPECT_LT(worst, 1.2);
  const Pose2& end = r.goal_paths[0].back();
  EXPECT_LE((end.head<2>() - goal.head<2>()).norm(), p.goal_tolerance_m + 1e-9);
}

TEST(NdWaypoints, RecoveriesDriveThePathAndHandBackToMrpt) {
  // The L round the wall with the stuck rule made to fire (progress of 10 m asked for within
  // 1 s): the navigator recovers along the path for 1.5 m, hands back to MRPT, recovers
  // again, … and reaches the goal with MRPT, without touching the wall, every command's rate
  // inside φ_a (the rate limit stays last).
  const RobotModel model = kiwi_test::ethonModel();
  NdParams p;
  p.robot_radius_m = 0.35;
  p.stuck_time_s = 1.0;
  p.stuck_progress_m = 10.0;
  p.max_recoveries = 50;
  NdPlannerStep nd(model, p);
  const std::vector<Eigen::Vector2d> path = lPath(3.5);
  const EpisodeResult r = wallEpisode(model, nd, path, Pose2(0, 0, 0), Pose2(4.0, 3.5, 0));
  ASSERT_EQ(r.goals_reached, 1) << r.failure << " status " << nd.navigator().status();
  EXPECT_EQ(nd.navigator().state(), NdNavigator::State::kReached);
  EXPECT_GE(nd.navigator().recoveries(), 3);  // 7.5 m of path, 1.5 m per recovery, MRPT between
  EXPECT_EQ(r.collisions, 0);
  EXPECT_GE(r.min_clearance_m, 0.0);
  EXPECT_EQ(r.slip_time_s, 0.0);
  EXPECT_EQ(nd.navigator().follower().rateInfeasible(), 0);
  double worst = 0.0;
  for (const Pose2& q : r.goal_paths[0]) worst = std::max(worst, distanceToPolyline(q.head<2>(), path));
  EXPECT_LT(worst, 1.2);
}

TEST(NdWaypoints, AReplanMidwayDoesNotStopTheRobot) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, phaseConfig(model));
  const world::World w = wallWorld();
  const Pose2 start(0, 0, 0), goal(4.0, 3.5, 0);
  world::LaserSimulator laser(exactLaser());
  NdParams p;
  p.robot_radius_m = 0.35;
  NdPlannerStep nd(model, p);
  // A new path every 1.05 s (between navigation steps too), alternating the L's leg
  // between y = 3.5 and y = 3.8, each from the robot's pose (as a global planner's replan
  // starts where the robot is).
  double now = 0.0;
  std::vector<double> replans_s;
  nd.setPathProvider(
      [&](const Pose2& from, const Pose2&, std::vector<Eigen::Vector2d>& out) {
        // The L's part ahead of the robot (after its nearest point), from the robot.
        const std::vector<Eigen::Vector2d> l = lPath(replans_s.size() % 2 == 0 ? 3.5 : 3.8);
        std::size_t nearest = 0;
        for (std::size_t i = 1; i < l.size(); ++i)
          if ((l[i] - from.head<2>()).norm() < (l[nearest] - from.head<2>()).norm()) nearest = i;
        out.assign(1, from.head<2>());
        out.insert(out.end(), l.begin() + static_cast<long>(nearest) + 1, l.end());
        replans_s.push_back(now);
        return true;
      },
      1.05);
  PlannerStep inner = nd.step();
  std::vector<double> speed_at;  // per control period, from the measured twist
  int stopped_after_replan = 0;  // periods within 0.5 s of a replan: a stop followed, or not navigating
  PlannerStep step = [&](const PlannerStepInput& in, PlannerStepOutput& out) {
    now = in.time_s;
    speed_at.push_back(in.twist.head<2>().norm());
    inner(in, out);
    // (MRPT stops on its own for a step when its PTG's inverse map misses the target — its
    // Newton solve fails for ~0.06 % of targets — so only the periods after a replan count.)
    const bool after_replan = replans_s.size() > 1 && now - replans_s.back() < 0.5;
    if (after_replan && (std::isfinite(nd.navigator().follower().stopEndTime()) ||
                         nd.navigator().state() != NdNavigator::State::kNavigating))
      ++stopped_after_replan;
  };
  EpisodeConfig cfg;
  cfg.robot_radius_m = 0.35;
  const EpisodeResult r = runEpisode(model, provider, w, laser, cfg, start, {goal}, step, p.goal_tolerance_m);
  ASSERT_EQ(r.goals_reached, 1) << r.failure << " status " << nd.navigator().status();
  EXPECT_EQ(r.collisions, 0);
  EXPECT_GE(r.min_clearance_m, 0.0);
  EXPECT_GT(nd.pathsFed(), 5);
  EXPECT_EQ(stopped_after_replan, 0);
  // Every step computed its command afresh (with the robot's clock MRPT could otherwise
  // continue the last one, and it did: 3 stops after replans).
  EXPECT_EQ(nd.navigator().continuations(), 0);
  // After every replan while moving (> 0.3 m/s), the next second keeps above half that speed.
  int checked = 0;
  for (double t : replans_s) {
    const std::size_t k = static_cast<std::size_t>(std::lround(t / cfg.control_period_s));
    if (k == 0 || k + 10 >= speed_at.size() || speed_at[k] < 0.3) continue;
    double lowest = 1e9;
    for (std::size_t j = k; j <= k + 10; ++j) lowest = std::min(lowest, speed_at[j]);
    EXPECT_GT(lowest, 0.5 * speed_at[k]) << "replan at " << t << " s";
    ++checked;
  }
  EXPECT_GT(checked, 3);
}

// ---- Grazing cases from the benchmark ----------------------------------------------------

namespace {
// config/demo_world.yaml as `kiwi_planner_bench` ran it when these cases grazed (kept here
// so the cases stay what they were if the demo room changes).
const char* const kDemoRoom = R"(
world:
  obstacles:
    - {type: polyline, name: walls, points: [[0, 0], [10, 0], [10, 8], [0, 8]], closed: true, thickness: 0.1}
    - {type: segment, name: partition, from: [5.0, 0.0], to: [5.0, 2.2], thickness: 0.1}
    - {type: polyline, name: shelf, points: [[1.5, 8.0], [1.5, 7.0], [2.6, 7.0]], thickness: 0.05}
    - {type: box, name: dining_table, center: [3.0, 5.5], size: [1.6, 0.9], yaw_deg: 0}
    - {type: circle, name: chair_south, center: [3.0, 4.75], radius: 0.2}
    - {type: box, name: desk, center: [7.2, 2.6], size: [1.2, 1.2], yaw_deg: 30}
    - {type: box, name: sofa, center: [8.2, 6.4], size: [2.0, 0.8], yaw_deg: -20}
    - {type: circle, name: pillar, center: [5.0, 4.2], radius: 0.3}
    - {type: circle, name: bin, center: [2.2, 2.6], radius: 0.25}
    - {type: circle, name: plant, center: [5.8, 6.9], radius: 0.35}
laser:
  fov_deg: 360
  beam_count: 360
  range_min: 0.05
  range_max: 8.0
  noise_stddev: 0.005
  seed: 1
  mount: [0.0, 0.0, 0.0]
robot_radius: 0.35
)";

// One sequence of `kiwi_planner_bench --planner nd` (seed `bench_seed`, sequence
// `sequence`): its 180-beam noisy laser, true and safe μ, footprint and ND parameters.
EpisodeResult benchSequence(LimitMode mode, unsigned bench_seed, unsigned sequence, const Pose2& start,
                            const std::vector<Pose2>& goals, int* guard_stops = nullptr,
                            bool contact_guard = true, int* guard_limits = nullptr) {
  const RobotModel model = kiwi_test::ethonModel();
  world::WorldFile wf;
  EXPECT_EQ(world::parseWorldYaml(kDemoRoom, "demo room", wf), "");
  world::LaserParams lp = wf.laser;
  lp.beam_count = 180;
  lp.angle_max_rad = lp.angle_min_rad + 2.0 * 3.14159265358979 * 179.0 / 180.0;
  lp.seed = bench_seed + sequence;
  world::LaserSimulator laser(lp);
  LimitsConfig lc;
  lc.mode = mode;
  lc.friction = model.params.usableFriction();
  const LimitsProvider provider(model, lc);
  EpisodeConfig ecfg;
  ecfg.robot_radius_m = wf.robot_radius_m;
  ecfg.true_friction = model.params.friction_coefficient;
  ecfg.safe_friction = model.params.usableFriction();
  NdParams np;
  np.robot_radius_m = wf.robot_radius_m;
  np.contact_guard = contact_guard;
  NdPlannerStep nd(model, np);
  const EpisodeResult r = runEpisode(model, provider, wf.world, laser, ecfg, start, goals, nd.step(), np.goal_tolerance_m);
  if (guard_stops) *guard_stops = nd.navigator().guardStops();
  if (guard_limits) *guard_limits = nd.navigator().contactGuardLimits();
  return r;
}
}  // namespace

TEST(NdGrazing, BenchSequenceThatTouchedTheTableCornerKeepsClear) {
  // Seed 1, sequence 3, phase-space limits: before the follower's fix ND braked at half
  // the rate (the first period after each of MRPT's stop requests repeated the measured
  // twist) and coasted 0.9 m from 0.54 m/s into the dining table's corner at (4.10, 6.10)
  // (clearance −0.077 m), then timed out on goal 1.
  const EpisodeResult r = benchSequence(LimitMode::kPhaseSpace, 1, 3, Pose2(1.5292982259233132, 6.1819131467544857, 0),
                                        {Pose2(4.7064080516744164, 5.6723401805124096, 0),
                                         Pose2(0.70081494980799697, 4.4105995105409939, 0),
                                         Pose2(0.91556440405357553, 1.8689802216816196, 0)});
  EXPECT_EQ(r.collisions, 0) << "first at " << r.first_collision_pose.transpose();
  EXPECT_GE(r.min_clearance_m, 0.0);
  EXPECT_EQ(r.goals_reached, 3) << r.failure;
  EXPECT_EQ(r.slip_time_s, 0.0);
}

TEST(NdGrazing, ConstantLimitsBrakeBeforeTheWall) {
  // Seed 1, sequence 13, constant worst-direction limits (0.29 m/s²: 1 m to brake from
  // 0.75 m/s): with the follower fixed, ND still drove at the east wall at 0.75 m/s on
  // paths that were free for MRPT (it checks their geometry, not the braking they need)
  // and its stop came too late (clearance −0.34 m). The braking-path check stops it in time
  // (the contact guard off here: with it on, the guard slows the approach first, below).
  const Pose2 start(4.5815087834732324, 6.472617925193954, 0);
  const std::vector<Pose2> goals = {Pose2(9.1749829723165313, 4.6182355734713285, 0),
                                    Pose2(4.8006292681504918, 6.4418867153345536, 0),
                                    Pose2(8.4141006208691671, 3.9005949826742374, 0)};
  int guard_stops = 0;
  const EpisodeResult r = benchSequence(LimitMode::kConstantWorst, 1, 13, start, goals, &guard_stops, false);
  EXPECT_EQ(r.collisions, 0) << "first at " << r.first_collision_pose.transpose();
  EXPECT_GE(r.min_clearance_m, 0.0);
  EXPECT_GE(r.goals_reached, 1) << r.failure;
  EXPECT_GT(guard_stops, 0);
  int guarded_stops = 0, guard_limits = 0;
  const EpisodeResult g = benchSequence(LimitMode::kConstantWorst, 1, 13, start, goals, &guarded_stops, true, &guard_limits);
  EXPECT_EQ(g.collisions, 0) << "first at " << g.first_collision_pose.transpose();
  EXPECT_GE(g.min_clearance_m, 0.0);
  EXPECT_GE(g.goals_reached, 1) << g.failure;
  EXPECT_GT(guard_limits, 0);
  std::printf("contact guard off: %d braking-path stops, clearance %.3f m; on: %d stops, %d guard cuts, clearance %.3f m\n",
              guard_stops, r.min_clearance_m, guarded_stops, guard_limits, g.min_clearance_m);
}

// ---- Along the global planner's paths ---------------------------------------------------

namespace {
// test/planners/doorway.yaml: two rooms joined by a 1.0 m door, the goal across the wall.
const char* const kDoorway = R"(
world:
  obstacles:
    - {type: polyline, name: walls, points: [[0, 0], [7, 0], [7, 4.5], [0, 4.5]], closed: true, thickness: 0.1}
    - {type: segment, name: wall_south, from: [3.5, 0.0], to: [3.5, 2.8], thickness: 0.1}
    - {type: segment, name: wall_north, from: [3.5, 3.8], to: [3.5, 4.5], thickness: 0.1}
laser:
  fov_deg: 360
  beam_count: 360
  range_min: 0.05
  range_max: 8.0
  noise_stddev: 0.005
  seed: 3
  mount: [0.0, 0.0, 0.0]
robot_radius: 0.35
)";

// ND on the kinematic robot with the nodes' navigation session (global path from the world
// rasterised as kiwi_world_sim publishes it, the planners' clearance, obstacle memory).
EpisodeResult alongGlobalPaths(const world::WorldFile& wf, const world::OccupancyGrid& map, const Pose2& start,
                               const std::vector<Pose2>& goals, const NdParams& np, double goal_timeout_s,
                               double* min_shape_m = nullptr) {
  const RobotModel model = kiwi_test::ethonModel();
  world::LaserSimulator laser(wf.laser);
  const LimitsProvider provider(model, phaseConfig(model));
  NavigationParams nav_params;
  nav_params.global.robot_radius_m = globalPathRadius(np.robot_radius_m, np.safety_margin_m);
  nav_params.global.inflation_radius_m =
      std::max(nav_params.global.inflation_radius_m, nav_params.global.robot_radius_m + 0.25);
  nav_params.obstacle_range_m = wf.laser.range_max_m;
  EXPECT_EQ(validate(nav_params), "");
  NavigationSession session(nav_params);
  EXPECT_EQ(session.setMap(map), "");
  EpisodeConfig cfg;
  cfg.robot_radius_m = wf.robot_radius_m;
  cfg.true_friction = model.params.friction_coefficient;
  cfg.safe_friction = model.params.usableFriction();
  cfg.goal_timeout_s = goal_timeout_s;
  cfg.navigation = &session;
  NdPlannerStep nd(model, np);
  PlannerStep inner = nd.step();
  double min_shape = 1e9;
  PlannerStep step = [&](const PlannerStepInput& in, PlannerStepOutput& out) {
    inner(in, out);
    min_shape = std::min(min_shape, nd.navigator().shapeRadius());
  };
  const EpisodeResult r = runEpisode(model, provider, wf.world, laser, cfg, start, goals, step, np.goal_tolerance_m);
  if (min_shape_m) *min_shape_m = min_shape;
  return r;
}
EpisodeResult alongGlobalPaths(const char* world_yaml, const Pose2& start, const std::vector<Pose2>& goals,
                               const NdParams& np, double goal_timeout_s, double* min_shape_m = nullptr) {
  world::WorldFile wf;
  EXPECT_EQ(world::parseWorldYaml(world_yaml, "world", wf), "");
  world::OccupancyGrid map;
  world::rasterize(wf.world, 0.05, 0.0, map);
  return alongGlobalPaths(wf, map, start, goals, np, goal_timeout_s, min_shape_m);
}
}  // namespace

TEST(NdGlobalPath, PassesTheDoorway) {
  // The global path leads through the 1.0 m door (the footprint is 0.70 m wide); ND follows
  // it through, as on the full stack (planner_nd_doorway.test): the PTG's shape, 0.50 m in
  // the rooms, is fitted to the door (0.9 m between the wall strips' ends), never below
  // footprint + least margin. (With a fixed 0.50 m shape the goal is not reached in 60 s.)
  NdParams np;
  double min_shape = 0.0;
  const EpisodeResult r = alongGlobalPaths(kDoorway, Pose2(1.5, 1.2, 0), {Pose2(5.5, 1.2, 0)}, np, 60.0, &min_shape);
  EXPECT_LT(min_shape, 0.45);
  EXPECT_GE(min_shape, np.robot_radius_m + np.min_safety_margin_m - 1e-9);
  EXPECT_EQ(r.goals_reached, 1) << r.failure;
  EXPECT_EQ(r.goals_without_path, 0);
  EXPECT_EQ(r.collisions, 0) << "first at " << r.first_collision_pose.transpose();
  EXPECT_GE(r.min_clearance_m, 0.0);
  EXPECT_EQ(r.slip_time_s, 0.0);
  EXPECT_LT(r.time_s, 30.0);
}

TEST(NdGlobalPath, DrivesTheDemosSevenGoals) {
  // config/demo_goals.yaml in the demo room (kDemoRoom), from (1, 1).
  NdParams np;
  const std::vector<Pose2> goals = {Pose2(3.6, 3.4, 0), Pose2(6.6, 4.6, 0), Pose2(8.6, 4.4, 0), Pose2(6.2, 1.0, 0),
                                    Pose2(3.8, 3.0, 0), Pose2(1.4, 4.4, 0), Pose2(4.4, 7.2, 0)};
  const EpisodeResult r = alongGlobalPaths(kDemoRoom, Pose2(1.0, 1.0, 0), goals, np, 60.0);
  EXPECT_EQ(r.goals_reached, 7) << r.failure;
  EXPECT_EQ(r.collisions, 0) << "first at " << r.first_collision_pose.transpose();
  EXPECT_GE(r.min_clearance_m, 0.0);
  EXPECT_EQ(r.slip_time_s, 0.0);
  for (std::size_t k = 0; k < r.goal_times_s.size(); ++k) std::printf("goal %zu: %.1f s\n", k + 1, r.goal_times_s[k]);
}

TEST(NdGlobalPath, DrivesTheDemosSevenGoalsOnItsMap) {
  // The same on worlds/demo_room.yaml, the map the demo drives on: the laser and the
  // collisions on its cells (obstacles up to a cell larger than the shapes).
  world::LoadedWorld loaded;
  ASSERT_EQ(world::loadWorldOrMap(std::string(KIWI_SOURCE_DIR) + "/worlds/demo_room.yaml", loaded), "");
  NdParams np;
  const std::vector<Pose2> goals = {Pose2(3.6, 3.4, 0), Pose2(6.6, 4.6, 0), Pose2(8.6, 4.4, 0), Pose2(6.2, 1.0, 0),
                                    Pose2(3.8, 3.0, 0), Pose2(1.4, 4.4, 0), Pose2(4.4, 7.2, 0)};
  const EpisodeResult r = alongGlobalPaths(loaded.file, loaded.map, Pose2(1.0, 1.0, 0), goals, np, 60.0);
  EXPECT_EQ(r.goals_reached, 7) << r.failure;
  EXPECT_EQ(r.collisions, 0) << "first at " << r.first_collision_pose.transpose();
  EXPECT_GE(r.min_clearance_m, 0.0);
  EXPECT_EQ(r.slip_time_s, 0.0);
  for (std::size_t k = 0; k < r.goal_times_s.size(); ++k) std::printf("goal %zu: %.1f s\n", k + 1, r.goal_times_s[k]);
}

// The time-optimal traversal of a path against independent computations: trapezoid closed
// forms under the constant limits (line, circle, rotation in place), a 1-D integration in
// the speed of the core's reserves under the phase-space limits, J' by finite differences,
// a circle's analytic tangent, row-by-row feasibility of the schedule, and the orderings that
// must hold (less friction → slower; no feasible schedule is faster).
#include "kiwi_controller/planners/time_optimal_path.hpp"
#include "kiwi_controller/core/limits.hpp"

#include "planners/planner_test_robot.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

namespace {

constexpr double kPi = 3.14159265358979323846;

LimitsConfig limitsConfig(const RobotModel& model, LimitMode mode, double friction_scale = 1.0) {
  LimitsConfig c;
  c.mode = mode;
  c.friction = friction_scale * model.params.usableFriction();
  return c;
}

/// Poses every `step_m` along a straight line from a to b at a fixed heading.
std::vector<Pose2> straightLine(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double theta,
                                double step_m = 0.01) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step_m)));
  std::vector<Pose2> path;
  for (int k = 0; k <= n; ++k) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(k) / n);
    path.emplace_back(p.x(), p.y(), theta);
  }
  return path;
}

/// Rest-to-rest time over a distance with speed limit V and acceleration limit A.
double trapezoidTime(double distance, double v_max, double a_max) {
  if (distance >= v_max * v_max / a_max) return distance / v_max + v_max / a_max;
  return 2.0 * std::sqrt(distance / a_max);
}

/// Rest-to-rest time over a length L of a path with a constant body tangent e (q = e ṡ,
/// J' = 0), under the phase-space limits of the core: the largest forward and backward
/// rates along e at the twist e ṡ (castRay on buildAccelerationSpace), the velocity reserve
/// along e. Integrated in ṡ (dt = dṡ / a, ds = ṡ dṡ / a; trapezoid rule, fine step) until the
/// speed-up and slow-down distances fill L — not the grid recursion of the code under test.
double oneDimensionalTime(const RobotModel& model, double friction, const Twist& e, double length) {
  HalfSpaceSet velocity;
  buildVelocitySpace(model, velocity);
  const double v_max = castRay(velocity, e).scale;
  const AccelerationSets sets;
  HalfSpaceSet accel;
  auto reserve = [&](double v, const Twist& direction) {
    buildAccelerationSpace(model, e * v, friction, sets, accel);
    const RayResult r = castRay(accel, direction);
    return r.entered ? r.scale : 0.0;
  };
  const int steps = 100000;
  const double dv = v_max / steps;
  double s_up = 0.0, t_up = 0.0, s_down = 0.0, t_down = 0.0;
  double up0 = reserve(0.0, e), down0 = reserve(0.0, -e);
  for (int k = 1; k <= steps; ++k) {
    const double v0 = (k - 1) * dv, v1 = k * dv;
    const double up1 = reserve(v1, e), down1 = reserve(v1, -e);
    EXPECT_GT(up1, 0.0);
    EXPECT_GT(down1, 0.0);
    const double ds_up = 0.5 * dv * (v0 / up0 + v1 / up1), dt_up = 0.5 * dv * (1.0 / up0 + 1.0 / up1);
    const double ds_down = 0.5 * dv * (v0 / down0 + v1 / down1);
    const double dt_down = 0.5 * dv * (1.0 / down0 + 1.0 / down1);
    if (s_up + s_down + ds_up + ds_down >= length) {
      const double f = (length - s_up - s_down) / (ds_up + ds_down);
      return t_up + t_down + f * (dt_up + dt_down);
    }
    s_up += ds_up;
    t_up += dt_up;
    s_down += ds_down;
    t_down += dt_down;
    up0 = up1;
    down0 = down1;
  }
  return t_up + t_down + (length - s_up - s_down) / v_max;
}

/// An executed path as a robot drives it: constant body twists for whole control periods,
/// sampled every dt (lines, arcs, a sideways arc, rotation in place, a sideways run).
std::vector<Pose2> executedPath(double dt_s = 0.02) {
  struct Leg {
    Twist twist;
    double duration_s;
  };
  const Leg legs[] = {{Twist(0.5, 0.0, 0.0), 4.0},  {Twist(0.5, 0.0, 0.5), 3.0},
                      {Twist(0.3, 0.2, -0.3), 3.0}, {Twist(0.0, 0.0, 0.8), 2.0},
                      {Twist(0.0, -0.4, 0.0), 3.0}};
  std::vector<Pose2> path{Pose2(1.0, -2.0, 0.3)};
  for (const Leg& leg : legs) {
    const int n = static_cast<int>(std::lround(leg.duration_s / dt_s));
    for (int k = 0; k < n; ++k) path.push_back(integrateTwist(path.back(), leg.twist, dt_s));
  }
  return path;
}

/// Largest row violation of one step of a schedule: the velocity rows at q = J √x and the
/// rate J u + J' x against φ_a(q), each row read from the provider's sets.
double stepViolation(const LimitsProvider& provider, const TimeOptimalPoint& p, double x, double u) {
  PlannerLimits limits;
  const Twist q = p.tangent * std::sqrt(x);
  provider.update(q, limits);
  const Twist rate = p.tangent * u + p.tangent_rate * x;
  return std::max(limits.velocity_space.violation(q), limits.acceleration_space.violation(rate));
}

/// True when points i and i + 1 belong to the same piece (a step of the schedule).
bool isStep(const TimeOptimalResult& r, std::size_t i) {
  return i + 1 < r.points.size() && !r.points[i + 1].piece_start;
}

}  // namespace

TEST(TimeOptimalGeometry, TangentRateMatchesFiniteDifferencesOfTheTangent) {
  // A curve in an arbitrary parameter σ with heading and position both varying.
  auto pose = [](double u) { return Pose2(std::cos(u) + 0.3 * u, 2.0 * std::sin(0.7 * u), 0.5 * std::sin(1.3 * u) + u); };
  auto dpose = [](double u) {
    return Eigen::Vector3d(-std::sin(u) + 0.3, 1.4 * std::cos(0.7 * u), 0.65 * std::cos(1.3 * u) + 1.0);
  };
  auto d2pose = [](double u) {
    return Eigen::Vector3d(-std::cos(u), -0.98 * std::sin(0.7 * u), -0.845 * std::sin(1.3 * u));
  };
  const double h = 1e-5;
  for (double u = -2.0; u <= 4.0; u += 0.37) {
    const Twist fd = (bodyTangent(pose(u + h), dpose(u + h)) - bodyTangent(pose(u - h), dpose(u - h))) / (2.0 * h);
    const Twist analytic = bodyTangentRate(pose(u), dpose(u), d2pose(u));
    EXPECT_LT((fd - analytic).norm(), 1e-7) << "σ = " << u;
  }
  // The body frame's own turn: a pure translation along x seen from a body turning at θ' = 1
  // has J = (cos θ, −sin θ, 1), so J' = (−sin θ, −cos θ, 0) with p'' = 0.
  const Twist rate = bodyTangentRate(Pose2(0, 0, 0.4), Eigen::Vector3d(1, 0, 1), Eigen::Vector3d::Zero());
  EXPECT_NEAR(rate.x(), -std::sin(0.4), 1e-12);
  EXPECT_NEAR(rate.y(), -std::cos(0.4), 1e-12);
  EXPECT_NEAR(rate.z(), 0.0, 1e-12);
}

TEST(TimeOptimalGeometry, ResampledCircleHasTheAnalyticTangentAndItsRate) {
  // p = R (cos φ, sin φ), θ = kφ: with α = (1 − k)φ and g = √(R² + r²k²) (ds = g dφ),
  // J = (−R sin α, R cos α, k)/g and J' = −R(1 − k)(cos α, sin α, 0)/g².
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  const double R = 1.0, k = 0.5;
  std::vector<Pose2> path;
  for (int j = 0; j <= 400; ++j) {
    const double phi = kPi * j / 400;
    path.emplace_back(R * std::cos(phi), R * std::sin(phi), k * phi);
  }
  const TimeOptimalResult result = timeOptimalTraversal(path, provider);
  ASSERT_TRUE(result.feasible) << result.reason;
  const double r = result.rotation_radius_m;
  EXPECT_DOUBLE_EQ(r, model.base_radius_m);
  const double g = std::sqrt(R * R + r * r * k * k);
  EXPECT_NEAR(result.length_m, g * kPi, 1e-3 * g * kPi);
  double worst_j = 0.0, worst_rate = 0.0, worst_fd = 0.0;
  const auto& pts = result.points;
  // Away from the ends, where the fit is one-sided (6–9 % on J' within 3σ of an end; the
  // schedule is at rest there).
  const double margin = 3.0 * result.smoothing_m;
  EXPECT_DOUBLE_EQ(result.smoothing_m, 0.02);  // clean samples: the narrowest fit
  for (std::size_t i = 1; i + 1 < pts.size(); ++i) {
    if (pts[i].s_m < margin || pts[i].s_m > result.length_m - margin) continue;
    const double phi = std::atan2(pts[i].pose.y(), pts[i].pose.x());
    const double a = (1.0 - k) * phi;
    const Twist j_ref = Twist(-R * std::sin(a), R * std::cos(a), k) / g;
    const Twist rate_ref = -R * (1.0 - k) * Twist(std::cos(a), std::sin(a), 0.0) / (g * g);
    worst_j = std::max(worst_j, (pts[i].tangent - j_ref).norm());
    worst_rate = std::max(worst_rate, (pts[i].tangent_rate - rate_ref).norm() / rate_ref.norm());
    // The grid's own tangents differentiate to its tangent rates.
    const Twist fd = (pts[i + 1].tangent - pts[i - 1].tangent) / (pts[i + 1].s_m - pts[i - 1].s_m);
    worst_fd = std::max(worst_fd, (fd - pts[i].tangent_rate).norm() / rate_ref.norm());
  }
  EXPECT_LT(worst_j, 1e-3);
  EXPECT_LT(worst_rate, 0.01);
  EXPECT_LT(worst_fd, 0.01);
  std::printf("[ circle geometry ] |J − J_ref| ≤ %.2e, |J' − J'_ref|/|J'_ref| ≤ %.2e, FD ≤ %.2e\n", worst_j,
              worst_rate, worst_fd);
}

TEST(TimeOptimal, StraightLineUnderConstantLimitsIsTheTrapezoid) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kConstantWorst));
  const ConstantLimits& c = provider.constantLimits();
  ASSERT_GT(c.linear_speed_mps, 0.0);
  ASSERT_GT(c.linear_accel_mps2, 0.0);
  // Along base_link x the prism's polygons reach V and A exactly (a vertex lies there).
  for (double length : {3.0, 0.2}) {
    const TimeOptimalResult result = timeOptimalTraversal(straightLine({0, 0}, {length, 0}, 0.0), provider);
    ASSERT_TRUE(result.feasible) << result.reason;
    const double expected = trapezoidTime(length, c.linear_speed_mps, c.linear_accel_mps2);
    EXPECT_NEAR(result.length_m, length, 1e-9);
    EXPECT_NEAR(result.time_s, expected, 2e-3 * expected) << "L = " << length;
    EXPECT_EQ(result.pieces, 1);
    EXPECT_EQ(result.points.front().sdot, 0.0);
    EXPECT_EQ(result.points.back().sdot, 0.0);
    std::printf("[ line, worst ] L = %.1f m: %.4f s (closed form %.4f s; V = %.3f m/s, A = %.3f m/s²)\n", length,
                result.time_s, expected, c.linear_speed_mps, c.linear_accel_mps2);
  }
}

TEST(TimeOptimal, StraightLineUnderPhaseSpaceLimitsMatchesTheOneDimensionalIntegration) {
  const RobotModel model = kiwi_test::ethonModel();
  const double mu = model.params.usableFriction();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  // Along base_link x, and along 50° with the heading at −20° (body direction 70°).
  struct Case {
    double direction, heading, length;
  };
  for (const Case& c : {Case{0.0, 0.0, 4.0}, Case{50.0, -20.0, 4.0}, Case{50.0, -20.0, 0.5}}) {
    const double d = c.direction * kPi / 180.0, h = c.heading * kPi / 180.0;
    const Eigen::Vector2d end = c.length * Eigen::Vector2d(std::cos(d), std::sin(d));
    const TimeOptimalResult result = timeOptimalTraversal(straightLine({0.3, 0.1}, Eigen::Vector2d(0.3, 0.1) + end, h), provider);
    ASSERT_TRUE(result.feasible) << result.reason;
    const Twist e(std::cos(d - h), std::sin(d - h), 0.0);
    const double expected = oneDimensionalTime(model, mu, e, c.length);
    EXPECT_NEAR(result.time_s, expected, 3e-3 * expected) << "direction " << c.direction;
    std::printf("[ line, phase ] body direction %.0f°, L = %.1f m: %.4f s (1-D integration %.4f s)\n",
                c.direction - c.heading, c.length, result.time_s, expected);
  }
}

TEST(TimeOptimal, StraightLineWhereTheMotorForceFallsWithSpeed) {
  // Ethon with 8 V and no current limit: the torque–speed line (back-EMF) binds before slip
  // at speed, so φ_a along the line shrinks with √x (Ethon's own 6 A limit keeps it constant).
  kiwi_controller::RobotParams params = kiwi_test::ethonParams();
  params.motor.voltage_V = 8.0;
  params.motor.current_limit_A = 0.0;
  params.motor.rated_torque_Nm = 0.0;
  const RobotModel model = kiwi_test::buildOrDie(params);
  const double mu = model.params.usableFriction();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  const Twist e(std::cos(0.4), std::sin(0.4), 0.0);
  HalfSpaceSet velocity, at_rest, at_speed;
  buildVelocitySpace(model, velocity);
  const double v_max = castRay(velocity, e).scale;
  buildAccelerationSpace(model, Twist::Zero(), mu, AccelerationSets(), at_rest);
  buildAccelerationSpace(model, e * v_max, mu, AccelerationSets(), at_speed);
  ASSERT_LT(castRay(at_speed, e).scale, 0.8 * castRay(at_rest, e).scale);  // the case this test is for
  const TimeOptimalResult result =
      timeOptimalTraversal(straightLine({0, 0}, 3.0 * Eigen::Vector2d(std::cos(0.4), std::sin(0.4)), 0.0), provider);
  ASSERT_TRUE(result.feasible) << result.reason;
  const double expected = oneDimensionalTime(model, mu, e, 3.0);
  EXPECT_NEAR(result.time_s, expected, 3e-3 * expected);
  std::printf("[ line, torque-limited ] a ahead %.3f → %.3f m/s² at %.3f m/s: %.4f s (1-D integration %.4f s)\n",
              castRay(at_rest, e).scale, castRay(at_speed, e).scale, v_max, result.time_s, expected);
}

TEST(TimeOptimal, TangentCircleUnderConstantLimitsIsTheTrapezoidInTheAngle) {
  // Heading along the tangent: q = (R φ̇, 0, φ̇) and rate (R φ̈, 0, φ̈); the prisms bound
  // φ̇ ≤ min(V/R, W) and |φ̈| ≤ min(A/R, Ξ).
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kConstantWorst));
  const ConstantLimits& c = provider.constantLimits();
  for (double R : {1.5, 20.0}) {
    const double sweep = R > 10.0 ? 0.15 : kPi;
    std::vector<Pose2> path;
    const int n = static_cast<int>(std::ceil(R * sweep / 0.01));
    for (int j = 0; j <= n; ++j) {
      const double phi = sweep * j / n;
      path.emplace_back(R * std::cos(phi), R * std::sin(phi), phi + kPi / 2.0);
    }
    const TimeOptimalResult result = timeOptimalTraversal(path, provider);
    ASSERT_TRUE(result.feasible) << result.reason;
    const double rate = std::min(c.linear_speed_mps / R, c.angular_speed_radps);
    const double accel = std::min(c.linear_accel_mps2 / R, c.angular_accel_radps2);
    const double expected = trapezoidTime(sweep, rate, accel);
    EXPECT_NEAR(result.time_s, expected, 3e-3 * expected) << "R = " << R;
    std::printf("[ circle, worst ] R = %.1f m, %.2f rad: %.4f s (closed form %.4f s)\n", R, sweep,
                result.time_s, expected);
  }
}

TEST(TimeOptimal, TangentCircleUnderPhaseSpaceLimitsMatchesTheOneDimensionalIntegration) {
  // Heading along the tangent: J = (R, 0, 1)/√(R² + r²) is constant and J' = 0, so the
  // turning terms of φ_a(J ṡ) are the only curvature there is. The speed can only approach
  // the core's turning reserve of J (where u = 0 leaves φ_a) and never pass it.
  const RobotModel model = kiwi_test::ethonModel();
  const double mu = model.params.usableFriction();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  for (double R : {0.6, 1.5}) {
    std::vector<Pose2> path;
    const double sweep = 3.0 * kPi;
    const int n = static_cast<int>(std::ceil(R * sweep / 0.01));
    for (int j = 0; j <= n; ++j) {
      const double phi = sweep * j / n;
      path.emplace_back(R * std::cos(phi), R * std::sin(phi), phi + kPi / 2.0);
    }
    const TimeOptimalResult result = timeOptimalTraversal(path, provider);
    ASSERT_TRUE(result.feasible) << result.reason;
    const double r = result.rotation_radius_m;
    const double g = std::sqrt(R * R + r * r);
    const Twist J = Twist(R, 0.0, 1.0) / g;
    const double expected = oneDimensionalTime(model, mu, J, g * sweep);
    EXPECT_NEAR(result.time_s, expected, 3e-3 * expected) << "R = " << R;
    const double reserve = turningReserve(model, J, mu);
    double peak = 0.0;
    for (const TimeOptimalPoint& p : result.points) peak = std::max(peak, p.sdot);
    EXPECT_LE(peak, reserve * (1.0 + 1e-3));
    std::printf("[ circle, phase ] R = %.1f m: %.4f s (1-D integration %.4f s), peak ṡ %.4f m/s (turning reserve %.4f)\n",
                R, result.time_s, expected, peak, reserve);
  }
}

TEST(TimeOptimal, RotationInPlace) {
  const RobotModel model = kiwi_test::ethonModel();
  const double theta_end = 1.5 * kPi;
  std::vector<Pose2> path;
  for (int j = 0; j <= 500; ++j) path.emplace_back(0.4, -0.2, 0.1 + theta_end * j / 500.0);
  {
    const LimitsProvider provider(model, limitsConfig(model, LimitMode::kConstantWorst));
    const ConstantLimits& c = provider.constantLimits();
    const TimeOptimalResult result = timeOptimalTraversal(path, provider);
    ASSERT_TRUE(result.feasible) << result.reason;
    EXPECT_NEAR(result.length_m, result.rotation_radius_m * theta_end, 1e-6);
    const double expected = trapezoidTime(theta_end, c.angular_speed_radps, c.angular_accel_radps2);
    EXPECT_NEAR(result.time_s, expected, 2e-3 * expected);
    std::printf("[ rotation, worst ] %.2f rad: %.4f s (closed form %.4f s)\n", theta_end, result.time_s, expected);
  }
  {
    const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
    const TimeOptimalResult result = timeOptimalTraversal(path, provider);
    ASSERT_TRUE(result.feasible) << result.reason;
    const double r = result.rotation_radius_m;
    // The holding term −ω² c of the offset CoG enters φ_a at each ω.
    const double expected = oneDimensionalTime(model, model.params.usableFriction(), Twist(0, 0, 1.0 / r), r * theta_end);
    EXPECT_NEAR(result.time_s, expected, 3e-3 * expected);
    std::printf("[ rotation, phase ] %.2f rad: %.4f s (1-D integration %.4f s)\n", theta_end, result.time_s, expected);
  }
}

TEST(TimeOptimal, CuspStopsAndAPauseChangesNothing) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kConstantWorst));
  const ConstantLimits& c = provider.constantLimits();
  const double one_way = trapezoidTime(1.0, c.linear_speed_mps, c.linear_accel_mps2);

  // Out 1 m and back: two pieces, at rest at the cusp, twice the one-way time.
  std::vector<Pose2> there_and_back = straightLine({0, 0}, {1, 0}, 0.0);
  const std::vector<Pose2> back = straightLine({1, 0}, {0, 0}, 0.0);
  there_and_back.insert(there_and_back.end(), back.begin() + 1, back.end());
  const TimeOptimalResult cusp = timeOptimalTraversal(there_and_back, provider);
  ASSERT_TRUE(cusp.feasible) << cusp.reason;
  EXPECT_EQ(cusp.pieces, 2);
  EXPECT_NEAR(cusp.length_m, 2.0, 1e-3);
  EXPECT_NEAR(cusp.time_s, 2.0 * one_way, 4e-3 * one_way);
  for (const TimeOptimalPoint& p : cusp.points) {
    if (p.piece_start) {
      EXPECT_EQ(p.sdot, 0.0) << "s = " << p.s_m;
    }
  }

  // Standing still for a while half-way (repeated poses) is not part of the geometry.
  std::vector<Pose2> paused = straightLine({0, 0}, {0.5, 0}, 0.0);
  paused.insert(paused.end(), 50, paused.back());
  const std::vector<Pose2> rest = straightLine({0.5, 0}, {1, 0}, 0.0);
  paused.insert(paused.end(), rest.begin() + 1, rest.end());
  const TimeOptimalResult pause = timeOptimalTraversal(paused, provider);
  ASSERT_TRUE(pause.feasible) << pause.reason;
  EXPECT_EQ(pause.pieces, 1);
  EXPECT_NEAR(pause.time_s, one_way, 2e-3 * one_way);
  std::printf("[ cusp ] out and back 2 × 1 m: %.4f s (2 × %.4f s); with a pause: %.4f s\n", cusp.time_s,
              one_way, pause.time_s);
}

TEST(TimeOptimal, ScheduleSatisfiesEveryRowAndNoFeasibleScheduleIsFaster) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  const TimeOptimalResult opt = timeOptimalTraversal(executedPath(), provider);
  ASSERT_TRUE(opt.feasible) << opt.reason;
  const auto& pts = opt.points;

  // The optimal schedule itself, row by row, with x_{i+1} = x_i + 2 u_i Δs.
  double worst = -kUnbounded;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!isStep(opt, i)) {
      EXPECT_EQ(pts[i].sdot, 0.0);  // every piece ends at rest
      continue;
    }
    const double x = pts[i].sdot * pts[i].sdot, xn = pts[i + 1].sdot * pts[i + 1].sdot;
    const double ds = pts[i + 1].s_m - pts[i].s_m;
    EXPECT_NEAR(xn, x + 2.0 * pts[i].sddot * ds, 1e-9);
    worst = std::max(worst, stepViolation(provider, pts[i], x, pts[i].sddot));
  }
  EXPECT_LE(worst, 1e-6);

  // A slower schedule of its own: ṡ at most half the maximum velocity curve at each point,
  // ramps of |s̈| ≤ 0.1 m/s² (x_{i+1} − x_i ≤ 2 · 0.1 · Δs both ways), at rest at the ends.
  const double ramp = 0.1;
  std::vector<double> x(pts.size(), 0.0);
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (!pts[i].piece_start)
      x[i] = std::min(0.25 * pts[i].sdot_max * pts[i].sdot_max, x[i - 1] + 2.0 * ramp * (pts[i].s_m - pts[i - 1].s_m));
  for (std::size_t i = pts.size() - 1; i-- > 0;) {
    if (isStep(opt, i)) x[i] = std::min(x[i], x[i + 1] + 2.0 * ramp * (pts[i + 1].s_m - pts[i].s_m));
    else x[i] = 0.0;
  }
  double slow_time = 0.0, slow_worst = -kUnbounded;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!isStep(opt, i)) continue;
    const double ds = pts[i + 1].s_m - pts[i].s_m;
    slow_worst = std::max(slow_worst, stepViolation(provider, pts[i], x[i], (x[i + 1] - x[i]) / (2.0 * ds)));
    slow_time += 2.0 * ds / (std::sqrt(x[i]) + std::sqrt(x[i + 1]));
  }
  ASSERT_LE(slow_worst, 1e-9) << "the slow schedule must be feasible for the comparison to mean anything";
  EXPECT_GE(slow_time, opt.time_s);
  std::printf("[ executed path ] %.3f m, %d pieces: optimal %.3f s, slow feasible schedule %.3f s\n", opt.length_m,
              opt.pieces, opt.time_s, slow_time);
}

TEST(TimeOptimal, AdmissibleSpeedsFormAnIntervalAlongTheExecutedPath) {
  // The bisections assume {x : the u-interval is non-empty} = [0, x_max].
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  const TimeOptimalResult opt = timeOptimalTraversal(executedPath(), provider);
  ASSERT_TRUE(opt.feasible) << opt.reason;
  HalfSpaceSet velocity;
  buildVelocitySpace(model, velocity);
  PlannerLimits scratch;
  double lo = 0.0, hi = 0.0;
  int checked = 0, bound_by_acceleration = 0;
  for (const TimeOptimalPoint& p : opt.points) {
    const double x_max = p.sdot_max * p.sdot_max;
    for (int j = 0; j <= 40; ++j) {
      EXPECT_TRUE(admissibleSddot(provider, p.tangent, p.tangent_rate, x_max * j / 40.0, scratch, lo, hi))
          << "s = " << p.s_m << ", x = " << x_max * j / 40.0;
      ++checked;
    }
    // Above x_max nothing is admissible (beyond the velocity rows, or with an empty interval).
    EXPECT_FALSE(admissibleSddot(provider, p.tangent, p.tangent_rate, 1.01 * x_max, scratch, lo, hi)) << "s = " << p.s_m;
    if (castRay(velocity, p.tangent).scale > 1.005 * p.sdot_max) ++bound_by_acceleration;
  }
  EXPECT_GT(bound_by_acceleration, 0);  // the check covers points where φ_a binds
  std::printf("[ interval ] %d samples, %zu points (%d where φ_a bounds x_max)\n", checked, opt.points.size(),
              bound_by_acceleration);
}

TEST(TimeOptimal, LessFrictionOrLowerConstantLimitsNeverSpeedUp) {
  const RobotModel model = kiwi_test::ethonModel();
  const std::vector<Pose2> path = executedPath();
  double previous = 0.0;
  for (double scale : {1.0, 0.75, 0.5}) {
    const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace, scale));
    const TimeOptimalResult r = timeOptimalTraversal(path, provider);
    ASSERT_TRUE(r.feasible) << r.reason;
    EXPECT_GT(r.time_s, previous) << "friction × " << scale;
    std::printf("[ monotone ] phase, μ × %.2f: %.4f s\n", scale, r.time_s);
    previous = r.time_s;
  }
  previous = 0.0;
  for (double scale : {1.0, 0.75, 0.5}) {
    // The constant prism shrinks with the friction it is fitted into.
    const LimitsProvider provider(model, limitsConfig(model, LimitMode::kConstantWorst, scale));
    const TimeOptimalResult r = timeOptimalTraversal(path, provider);
    ASSERT_TRUE(r.feasible) << r.reason;
    EXPECT_GT(r.time_s, previous) << "friction × " << scale;
    std::printf("[ monotone ] worst, μ × %.2f: %.4f s (A = %.3f m/s²)\n", scale, r.time_s,
                provider.constantLimits().linear_accel_mps2);
    previous = r.time_s;
  }
}

TEST(TimeOptimal, HalvingTheStepChangesTheTimeByLessThanHalfAPercent) {
  const RobotModel model = kiwi_test::ethonModel();
  const std::vector<Pose2> path = executedPath();
  for (LimitMode mode : {LimitMode::kPhaseSpace, LimitMode::kConstantWorst}) {
    const LimitsProvider provider(model, limitsConfig(model, mode));
    TimeOptimalParams coarse, fine;
    fine.ds_m = 0.5 * coarse.ds_m;
    fine.max_tangent_turn = 0.5 * coarse.max_tangent_turn;
    const TimeOptimalResult a = timeOptimalTraversal(path, provider, coarse);
    const TimeOptimalResult b = timeOptimalTraversal(path, provider, fine);
    ASSERT_TRUE(a.feasible && b.feasible) << a.reason << b.reason;
    EXPECT_LT(std::abs(a.time_s - b.time_s), 5e-3 * b.time_s) << limitModeName(mode);
    std::printf("[ convergence ] %s: ds %.3f m → %.4f s, ds %.3f m → %.4f s (%.3f %%)\n", limitModeName(mode),
                coarse.ds_m, a.time_s, fine.ds_m, b.time_s, 100.0 * (a.time_s - b.time_s) / b.time_s);
  }
}

TEST(TimeOptimal, CentimetreNoiseDoesNotInventCurvature) {
  // A straight run sampled every 1 cm with 1 cm of position noise and 0.02 rad of heading
  // noise: the fitted tangent rate stays small and the time stays near the clean line's.
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  const double clean = oneDimensionalTime(model, model.params.usableFriction(), Twist(1, 0, 0), 3.0);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> position(0.0, 0.01), heading(0.0, 0.02);
  std::vector<Pose2> path = straightLine({0, 0}, {3, 0}, 0.0);
  for (Pose2& p : path) p += Pose2(position(rng), position(rng), heading(rng));
  const TimeOptimalResult r = timeOptimalTraversal(path, provider);
  ASSERT_TRUE(r.feasible) << r.reason;
  double worst_rate = 0.0;
  for (const TimeOptimalPoint& p : r.points) worst_rate = std::max(worst_rate, p.tangent_rate.norm());
  EXPECT_LT(worst_rate, 3.0);
  EXPECT_NEAR(r.time_s, clean, 0.02 * clean);
  // The estimate pools x, y (1 cm) and r·θ (0.6 cm); the width follows from it.
  EXPECT_GT(r.noise_m, 0.006);
  EXPECT_LT(r.noise_m, 0.011);
  EXPECT_GT(r.smoothing_m, 0.1);
  const TimeOptimalResult unfiltered = timeOptimalTraversal(straightLine({0, 0}, {3, 0}, 0.0), provider);
  EXPECT_LT(unfiltered.noise_m, 1e-9);
  EXPECT_DOUBLE_EQ(unfiltered.smoothing_m, 0.02);
  std::printf("[ noise ] 1 cm / 0.02 rad on 3 m: %.4f s (clean %.4f s), noise %.4f m, width %.3f m, max |J'| %.2f 1/m\n",
              r.time_s, clean, r.noise_m, r.smoothing_m, worst_rate);
}

TEST(TimeOptimal, SparseSamplesOfAnArcGiveTheDenseTime) {
  // The benchmark's kinematic robot records one pose per 0.1 s control period.
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  std::vector<Pose2> dense{Pose2(0, 0, 0)}, sparse{Pose2(0, 0, 0)};
  const Twist q(0.8, 0.1, 0.4);
  for (int k = 0; k < 600; ++k) dense.push_back(integrateTwist(dense.back(), q, 0.01));
  for (int k = 0; k < 60; ++k) sparse.push_back(integrateTwist(sparse.back(), q, 0.1));
  const TimeOptimalResult a = timeOptimalTraversal(dense, provider);
  const TimeOptimalResult b = timeOptimalTraversal(sparse, provider);
  ASSERT_TRUE(a.feasible && b.feasible) << a.reason << b.reason;
  EXPECT_NEAR(b.time_s, a.time_s, 0.01 * a.time_s);
  EXPECT_NEAR(b.length_m, a.length_m, 0.005 * a.length_m);
  std::printf("[ sparse ] 8 cm samples %.4f s vs 0.8 cm samples %.4f s\n", b.time_s, a.time_s);
}

TEST(TimeOptimal, InfeasibleLimitsSayWhere) {
  const RobotModel model = kiwi_test::ethonModel();
  const std::vector<Pose2> path = straightLine({0, 0}, {1, 0}, 0.0);
  // μ = 0: φ_a(0) = {0}, so the robot can hold still but never start.
  LimitsConfig stuck = limitsConfig(model, LimitMode::kPhaseSpace);
  stuck.friction = 0.0;
  const TimeOptimalResult a = timeOptimalTraversal(path, LimitsProvider(model, stuck));
  EXPECT_FALSE(a.feasible);
  EXPECT_EQ(a.reason.rfind("the schedule comes to rest inside the path at s = ", 0), 0u) << a.reason;
  // μ < 0: φ_a(0) is empty.
  LimitsConfig empty = limitsConfig(model, LimitMode::kPhaseSpace);
  empty.friction = -0.1;
  const TimeOptimalResult b = timeOptimalTraversal(path, LimitsProvider(model, empty));
  EXPECT_FALSE(b.feasible);
  EXPECT_EQ(b.reason, "the acceleration space at rest admits no rate along the path at s = 0 m");
}

TEST(TimeOptimal, BadInputNamesTheField) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  const std::vector<Pose2> path = straightLine({0, 0}, {1, 0}, 0.0);
  TimeOptimalParams p;
  p.ds_m = 0.0;
  EXPECT_EQ(timeOptimalTraversal(path, provider, p).reason.rfind("ds_m:", 0), 0u);
  p = TimeOptimalParams();
  p.smoothing_m = -1.0;
  EXPECT_EQ(timeOptimalTraversal(path, provider, p).reason.rfind("smoothing_m:", 0), 0u);
  const TimeOptimalResult one = timeOptimalTraversal({Pose2(0, 0, 0)}, provider);
  EXPECT_FALSE(one.feasible);
  EXPECT_EQ(one.reason.rfind("path_odom:", 0), 0u);
  std::vector<Pose2> broken = path;
  broken[7].y() = std::nan("");
  EXPECT_EQ(timeOptimalTraversal(broken, provider).reason, "path_odom[7]: not finite");
  // A robot that never moved: feasible, zero time.
  const TimeOptimalResult still = timeOptimalTraversal(std::vector<Pose2>(5, Pose2(1, 2, 3)), provider);
  EXPECT_TRUE(still.feasible);
  EXPECT_EQ(still.time_s, 0.0);
}

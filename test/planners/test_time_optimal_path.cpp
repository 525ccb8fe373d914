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

constexpr double kPeriod = 0.1;  // the benchmark's control period [s]

/// A leg driven like the DWA drives it: each period one command c, held for the period (the
/// kinematic robot), with (c − c_prev)/dt ∈ φ_a(c_prev) and c ∈ φ_v. The command is v·e along
/// the direction e (unit in the metric) that `direction` asks for at the current pose, v the
/// largest the two sets allow (an interval in v: each row is linear in v) below the braking
/// speed √(2 b · remaining) and `top_speed` (what a planner's look-ahead would hold it to) —
/// or the smallest they allow when that is above the cap (braking as hard as the window
/// lets). Ends when less than 2 cm remain at under 0.05 m/s (the DWA's goal check) or the
/// remaining distance runs out; `ok` is false if the window ever held no twist along e.
struct DiscreteLeg {
  std::vector<Pose2> poses;
  std::vector<Twist> commands;
  double time_s = 0.0;
  bool ok = true;
};

template <typename Direction, typename Remaining>
DiscreteLeg drivePeriods(const LimitsProvider& provider, const Pose2& start, double braking_mps2, double top_speed,
                         const Direction& direction, const Remaining& remaining) {
  DiscreteLeg leg;
  leg.poses.push_back(start);
  Twist c = Twist::Zero();
  PlannerLimits limits;
  for (int k = 0; k < 5000; ++k) {
    const Pose2& pose = leg.poses.back();
    const double left = remaining(pose);
    if ((left < 0.02 && c.head<2>().norm() < 0.05) || left <= 0.0) break;
    const Twist e = direction(pose, c);
    provider.update(c, limits);
    double lo = 0.0, hi = kUnbounded;
    auto bound = [&](const HalfSpaceSet& set, double scale, const Twist& shift) {
      for (int row = 0; row < set.size; ++row) {
        const double a = set.normal[row].dot(e), b = set.offset[row] * scale + set.normal[row].dot(shift);
        if (a > 1e-12) hi = std::min(hi, b / a);
        else if (a < -1e-12) lo = std::max(lo, b / a);
        else EXPECT_GE(b, -1e-9) << "a row the direction cannot change is violated";
      }
    };
    bound(limits.acceleration_space, kPeriod, c);  // n·(v e − c) ≤ b dt
    bound(limits.velocity_space, 1.0, Twist::Zero());
    if (lo > hi + 1e-9) {
      leg.ok = false;
      break;
    }
    const double v = std::max(lo, std::min({std::sqrt(2.0 * braking_mps2 * left), top_speed, hi}));
    c = v * e;
    leg.commands.push_back(c);
    leg.poses.push_back(integrateTwist(pose, c, kPeriod));
  }
  leg.time_s = kPeriod * static_cast<double>(leg.commands.size());
  return leg;
}

/// Metric unit vector of a twist (|e| = 1 in (x, y, r·θ)).
Twist metricUnit(const Twist& q, double r) { return q / std::hypot(q.x(), q.y(), r * q.z()); }

/// Rest-to-rest or partial trapezoid on a line: from speed v0 to at most v1, V and A.
double trapezoidTime(double distance, double v0, double v1, double v_max, double a_max) {
  const double ramps = (2.0 * v_max * v_max - v0 * v0 - v1 * v1) / (2.0 * a_max);
  if (distance >= ramps) return (2.0 * v_max - v0 - v1) / a_max + (distance - ramps) / v_max;
  // Triangle: peak v with (v² − v0²)/2A + (v² − v1²)/2A = distance.
  const double peak = std::sqrt(a_max * distance + 0.5 * (v0 * v0 + v1 * v1));
  return (2.0 * peak - v0 - v1) / a_max;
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

TEST(TimeOptimalPeriods, PeriodTwistInvertsIntegrateTwist) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const Pose2 from(3.0 * u(rng), 3.0 * u(rng), 4.0 * u(rng));
    const Twist q(u(rng), u(rng), k % 10 == 0 ? 0.0 : 3.0 * u(rng));
    const Twist back = periodTwist(from, integrateTwist(from, q, kPeriod), kPeriod);
    EXPECT_LT((back - q).norm(), 1e-9) << q.transpose();
  }
}

TEST(TimeOptimalPeriods, ContinuousScheduleHasThePlannersRatesAndPassesThroughTheMiddlePoses) {
  // A random staircase of commands (kinematic robot: each held for a period).
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Twist> c{Twist(0.1, -0.05, 0.3)};  // c_0: the twist before the leg
  std::vector<Pose2> poses{Pose2(0.5, -1.0, 2.0)};
  for (int k = 1; k <= 60; ++k) {
    c.push_back(c.back() + kPeriod * Twist(0.8 * u(rng), 0.8 * u(rng), 2.0 * u(rng)));
    poses.push_back(integrateTwist(poses.back(), c.back(), kPeriod));
  }
  const std::vector<TwistRamp> ramps = continuousScheduleOfPeriods(poses, c[0], kPeriod);
  ASSERT_EQ(ramps.size(), poses.size());  // half, N − 1 whole, half
  double duration = 0.0, worst_join = 0.0;
  for (const TwistRamp& ramp : ramps) duration += ramp.duration_s;
  EXPECT_NEAR(duration, kPeriod * 60, 1e-12);
  EXPECT_LT((ramps.front().from - 0.5 * (c[0] + c[1])).norm(), 1e-9);
  EXPECT_LT((ramps.back().to - c.back()).norm(), 1e-9);
  EXPECT_LT((ramps.front().start - poses.front()).norm(), 1e-12);
  for (std::size_t k = 1; k + 1 < ramps.size(); ++k) {
    // Ramp k runs from the middle of period k (the staircase's pose there) at c_k to c_{k+1}.
    EXPECT_LT((ramps[k].start - integrateTwist(poses[k - 1], c[k], 0.5 * kPeriod)).norm(), 1e-9);
    EXPECT_LT(((ramps[k].to - ramps[k].from) / ramps[k].duration_s - (c[k + 1] - c[k]) / kPeriod).norm(), 1e-7);
  }
  for (std::size_t k = 0; k + 1 < ramps.size(); ++k)
    worst_join = std::max(worst_join, (rampPose(ramps[k], ramps[k].duration_s, 64) - ramps[k + 1].start).norm());
  const double end_gap = (rampPose(ramps.back(), ramps.back().duration_s, 64) - poses.back()).norm();
  EXPECT_LT(end_gap, 1e-9);  // the last half period holds c_N: the staircase's own motion
  // |Δc| ≤ 0.14 m/s per period here: the ramp and the staircase part by O(|Δc| dt²).
  EXPECT_LT(worst_join, 2e-3);
  std::printf("[ ramps ] 60 periods: ramp ends within %.2e of the next middle pose\n", worst_join);
}

TEST(TimeOptimalPeriods, StaircaseOnALineIsOnePeriodAheadOfTheTrapezoidAndTheYardstickCountsIt) {
  // The discrete trapezoid under the worst prism along body x (a vertex of both polygons):
  // commands k·A·dt for k = 1..n (n·A·dt ≤ V), m periods at v_c = n·A·dt, then (n − 1)·A·dt
  // down to A·dt. Its length is L = v_c·dt·(n + m) and its twist is 0 after N = 2n + m − 1
  // periods: one period before the continuous trapezoid of the same top speed, L/v_c + v_c/A
  // = (2n + m)·dt — the staircase jumps to A·dt at the start and from A·dt to 0 at the end.
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kConstantWorst));
  const ConstantLimits& lim = provider.constantLimits();
  const double V = lim.linear_speed_mps, A = lim.linear_accel_mps2, step = A * kPeriod;
  const int n = static_cast<int>(std::floor(V / step)), m = 40;
  std::vector<double> v;
  for (int k = 1; k <= n; ++k) v.push_back(k * step);
  for (int k = 0; k < m; ++k) v.push_back(n * step);
  for (int k = n - 1; k >= 1; --k) v.push_back(k * step);
  std::vector<Pose2> poses{Pose2(0.2, 0.3, 0.0)};
  PlannerLimits limits;
  double previous = 0.0;
  for (double speed : v) {
    provider.update(Twist(previous, 0, 0), limits);
    ASSERT_TRUE(limits.acceleration_space.contains(Twist((speed - previous) / kPeriod, 0, 0), 1e-9));
    poses.push_back(integrateTwist(poses.back(), Twist(speed, 0, 0), kPeriod));
    previous = speed;
  }
  const int periods = static_cast<int>(v.size());
  ASSERT_EQ(periods, 2 * n + m - 1);
  const double L = poses.back().x() - poses.front().x(), v_c = n * step, actual = periods * kPeriod;
  EXPECT_NEAR(L, v_c * kPeriod * (n + m), 1e-9);
  EXPECT_NEAR(trapezoidTime(L, v_c, A) - actual, kPeriod, 1e-9);  // the discrete advantage
  const double rest_to_rest = trapezoidTime(L, V, A);  // what the fitted yardstick compares with

  // The yardstick of the leg: from (c_0 + c_1)/2 = A·dt/2 to at most c_N = A·dt, closed form,
  // over the continuous schedule's length: its first half period, from A·dt/2 to A·dt, covers
  // A·dt²/8 less than the staircase's A·dt²/2.
  const TimeOptimalResult r = timeOptimalTraversalOfPeriods(poses, Twist::Zero(), kPeriod, provider);
  ASSERT_TRUE(r.feasible) << r.reason;
  EXPECT_FALSE(r.start_lowered);
  EXPECT_EQ(r.pieces, 1);
  const double length = L - A * kPeriod * kPeriod / 8.0;
  EXPECT_NEAR(r.length_m, length, 1e-9 * L);
  const double expected = trapezoidTime(length, 0.5 * step, step, V, A);
  EXPECT_NEAR(r.time_s, expected, 2e-3 * expected);
  EXPECT_NEAR(r.points.front().sdot, 0.5 * step, 1e-9);
  EXPECT_LE(r.points.back().sdot, step + 1e-9);
  // ε = 0.2 % (the grid): the ratio is at least 1 − ε, and at most what the top speed lost
  // to the integer n costs in closed form (+ ε).
  const double eps = 2e-3;
  EXPECT_GE(actual / r.time_s, 1.0 - eps);
  EXPECT_LE(actual / r.time_s, actual / expected + eps);
  std::printf("[ staircase, line ] L = %.3f m, %d periods = %.2f s; trapezoid of v_c %.2f s (one period more); "
              "rest to rest at V %.3f s (ratio %.3f); yardstick %.3f s (closed form %.3f s), ratio %.4f\n",
              L, periods, actual, trapezoidTime(L, v_c, A), rest_to_rest, actual / rest_to_rest, r.time_s, expected,
              actual / r.time_s);
}

TEST(TimeOptimalPeriods, DwaLikeLegsOnLinesAndArcsAreNeverFasterThanTheYardstick) {
  // The DWA's way of driving (drivePeriods) on a line, on an arc at a fixed heading (the
  // command turns each period: a polygon with a kink per period) and on an arc with the
  // heading along it (constant J, turning terms), under the phase-space limits and the worst
  // prism. The yardstick is a lower bound of each leg's time: ratio ≥ 1 − ε, ε = 0.2 % (the
  // TOPP grid) in the constant modes and 0.5 % in phase mode (the planner checks each rate
  // against φ_a at the period's start twist, the continuous schedule against φ_a along the
  // ramp). And not loose: these legs brake at 0.7 of the smallest reserve (the DWA's braking
  // fraction), take the fixed-heading arc at 0.8 of it and come within 25 % of it; where the
  // legs drive at the limit (the tangent arcs, held at the turning reserve) within 1 %.
  const RobotModel model = kiwi_test::ethonModel();
  const double mu = model.params.usableFriction();
  const double r = model.base_radius_m;
  const double R = 1.2, sweep = 0.75 * kPi;
  const Eigen::Vector2d centre(0.3, -0.2);
  auto angleOf = [&](const Pose2& p) { return std::atan2(p.y() - centre.y(), p.x() - centre.x()); };
  for (LimitMode mode : {LimitMode::kPhaseSpace, LimitMode::kConstantWorst}) {
    const LimitsProvider provider(model, limitsConfig(model, mode));
    PlannerLimits at_rest;
    provider.update(Twist::Zero(), at_rest);
    double smallest = kUnbounded;
    for (int k = 0; k < 16; ++k) smallest = std::min(smallest, linearReserveAtAngular(at_rest.acceleration_space, k * kPi / 8, 0.0));
    const double braking = 0.7 * smallest;
    const double eps = mode == LimitMode::kPhaseSpace ? 5e-3 : 2e-3;
    // At a fixed heading the body direction of the arc turns through φ_v's slow directions
    // (the rim speeds) and the turn needs v²/R across: held below the slowest and to 0.8 of
    // the smallest rate reserve across, as a planner's horizon would.
    double slowest = kUnbounded;
    for (int k = 0; k < 360; ++k) slowest = std::min(slowest, linearReserveAtAngular(at_rest.velocity_space, k * kPi / 180, 0.0));

    // A line at 40° in odom, heading −30°.
    const Eigen::Vector2d a(0.0, 0.5), dir(std::cos(0.7), std::sin(0.7));
    const double length = 3.0;
    const DiscreteLeg line = drivePeriods(
        provider, Pose2(a.x(), a.y(), -0.5), braking, kUnbounded,
        [&](const Pose2& p, const Twist&) {
          const double c = std::cos(p.z()), s = std::sin(p.z());
          return metricUnit(Twist(c * dir.x() + s * dir.y(), -s * dir.x() + c * dir.y(), 0.0), r);
        },
        [&](const Pose2& p) { return length - (p.head<2>() - a).dot(dir); });
    // The arc at a fixed heading: aim at the circle a little ahead (the next period's arc).
    const DiscreteLeg fixed = drivePeriods(
        provider, Pose2(centre.x() + R, centre.y(), 0.4), braking, std::min(0.95 * slowest, std::sqrt(0.8 * smallest * R)),
        [&](const Pose2& p, const Twist& c) {
          const double ahead = angleOf(p) + std::max(0.02, c.head<2>().norm() * kPeriod / R);
          const Eigen::Vector2d d = centre + R * Eigen::Vector2d(std::cos(ahead), std::sin(ahead)) - p.head<2>();
          const double cs = std::cos(p.z()), sn = std::sin(p.z());
          return metricUnit(Twist(cs * d.x() + sn * d.y(), -sn * d.x() + cs * d.y(), 0.0), r);
        },
        [&](const Pose2& p) {
          double phi = angleOf(p);
          if (phi < -0.5) phi += 2.0 * kPi;
          return R * (sweep - phi);
        });
    // The arc with the heading along it: body twist ∝ (R, 0, 1), held below its turning reserve.
    const Twist along = metricUnit(Twist(R, 0.0, 1.0), r);
    const double cap = 0.9 * turningReserve(model, along, mu);
    const DiscreteLeg tangent = drivePeriods(
        provider, Pose2(centre.x() + R, centre.y(), kPi / 2), braking, cap,
        [&](const Pose2&, const Twist&) { return along; },
        [&](const Pose2& p) {
          double phi = angleOf(p);
          if (phi < -0.5) phi += 2.0 * kPi;
          return std::hypot(R, r) * (sweep - phi);  // metric arc length
        });
    struct Case {
      const char* name;
      const DiscreteLeg* leg;
    };
    for (const Case& c : {Case{"line", &line}, Case{"arc, fixed heading", &fixed}, Case{"arc, heading along", &tangent}}) {
      ASSERT_TRUE(c.leg->ok) << limitModeName(mode) << ", " << c.name << ": the test's planner left its window";
      ASSERT_GT(c.leg->commands.size(), 20u) << c.name;
      const TimeOptimalResult opt = timeOptimalTraversalOfPeriods(c.leg->poses, Twist::Zero(), kPeriod, provider);
      ASSERT_TRUE(opt.feasible) << c.name << ": " << opt.reason;
      const double ratio = c.leg->time_s / opt.time_s;
      EXPECT_GE(ratio, 1.0 - eps) << limitModeName(mode) << ", " << c.name;
      EXPECT_LE(ratio, c.leg == &tangent ? 1.01 : 1.25) << limitModeName(mode) << ", " << c.name;
      // The old yardstick, fitted to the staircase from rest to rest (for the record).
      TimeOptimalParams narrow;
      narrow.smoothing_m = 0.02;
      const TimeOptimalResult fitted = timeOptimalTraversal(c.leg->poses, provider, narrow);
      std::printf("[ dwa-like ] %s, %s: %.1f s, yardstick %.3f s (ratio %.4f%s); fitted 2 cm, rest to rest: ratio %.3f\n",
                  limitModeName(mode), c.name, c.leg->time_s, opt.time_s, ratio, opt.start_lowered ? ", start lowered" : "",
                  fitted.feasible ? c.leg->time_s / fitted.time_s : NAN);
    }
  }
}

TEST(TimeOptimalPeriods, RampGeometryIsTheTwistsDirectionAndItsRateAlongS) {
  // One ramp that turns both the twist's direction and the body (ω changes sign): the grid's
  // J must be q/|q| (metric) and J' its derivative in s — so J s̈ + J' ṡ² is the body-twist
  // rate q̇ = (to − from)/T, the quantity the DWA checks as (c_k − c_{k−1})/dt.
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kPhaseSpace));
  const TwistRamp ramp{Pose2(0.2, 0.1, 0.3), Twist(0.4, 0.1, 0.8), Twist(0.1, 0.5, -0.6), 0.5};
  const TimeOptimalResult r = timeOptimalTraversalOfRamps({ramp}, provider);
  ASSERT_TRUE(r.feasible) << r.reason;
  const double rr = r.rotation_radius_m;
  const Twist d = ramp.to - ramp.from;
  double worst_direction = 0.0, worst_rate = 0.0, worst_pose = 0.0;
  double s = 0.0, t = 0.0;
  const int fine = 20000;
  std::size_t i = 0;
  for (int k = 0; k <= fine && i < r.points.size(); ++k) {
    // March the ramp in time, exactly in s (fine trapezoid), to each grid point's s.
    const Twist q = ramp.from + (t / ramp.duration_s) * d;
    while (i < r.points.size() && r.points[i].s_m <= s + 1e-12) {
      worst_direction = std::max(worst_direction, (r.points[i].tangent - metricUnit(q, rr)).norm());
      worst_pose = std::max(worst_pose, (r.points[i].pose - rampPose(ramp, t, 256)).norm());
      // dJ/ds by a central difference in time: (J(t + δ) − J(t − δ)) / ∫ṡ (Simpson).
      const double delta = 1e-4;
      auto at = [&](double tq) { return Twist(ramp.from + (tq / ramp.duration_s) * d); };
      auto speed = [&](const Twist& v) { return std::hypot(v.x(), v.y(), rr * v.z()); };
      const double ta = std::max(0.0, t - delta), tb = std::min(ramp.duration_s, t + delta);
      const double arc = (tb - ta) / 6.0 * (speed(at(ta)) + 4.0 * speed(at(0.5 * (ta + tb))) + speed(at(tb)));
      const Twist fd = (metricUnit(at(tb), rr) - metricUnit(at(ta), rr)) / arc;
      worst_rate = std::max(worst_rate, (fd - r.points[i].tangent_rate).norm() / fd.norm());
      ++i;
    }
    const double h = ramp.duration_s / fine;
    const Twist q1 = ramp.from + ((t + h) / ramp.duration_s) * d;
    s += 0.5 * h * (std::hypot(q.x(), q.y(), rr * q.z()) + std::hypot(q1.x(), q1.y(), rr * q1.z()));
    t += h;
  }
  EXPECT_EQ(i, r.points.size());
  EXPECT_LT(worst_direction, 2e-3);  // the march finds each point's s to ~2e-5 m
  EXPECT_LT(worst_rate, 2e-3);
  EXPECT_LT(worst_pose, 2e-3);
  std::printf("[ ramp geometry ] %zu points: |J − q/|q|| ≤ %.1e, |FD(J) − J'| ≤ %.1e (rel.), pose ≤ %.1e\n",
              r.points.size(), worst_direction, worst_rate, worst_pose);
}

TEST(TimeOptimalPeriods, StopsCutThePathAndBadInputNamesTheField) {
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kConstantWorst));
  const ConstantLimits& c = provider.constantLimits();
  // Out 0.5 m along x, a stop, back 0.5 m: a ramp through zero (from +v to −v) is a cusp.
  std::vector<TwistRamp> ramps;
  const double v = 0.2, t_ramp = 2.0 * v / c.linear_accel_mps2;
  ramps.push_back(TwistRamp{Pose2::Zero(), Twist(v, 0, 0), Twist(v, 0, 0), 1.0});
  ramps.push_back(TwistRamp{Pose2(v, 0, 0), Twist(v, 0, 0), Twist(-v, 0, 0), t_ramp});
  const TimeOptimalResult r = timeOptimalTraversalOfRamps(ramps, provider);
  ASSERT_TRUE(r.feasible) << r.reason;
  EXPECT_EQ(r.pieces, 2);
  const double out = v + 0.5 * v * 0.5 * t_ramp, back = 0.5 * v * 0.5 * t_ramp;
  EXPECT_NEAR(r.length_m, out + back, 1e-6);
  // Piece 1 from v to rest over `out`, piece 2 from rest to at most v over `back`.
  const double expected = trapezoidTime(out, v, 0.0, c.linear_speed_mps, c.linear_accel_mps2) +
                          trapezoidTime(back, 0.0, v, c.linear_speed_mps, c.linear_accel_mps2);
  EXPECT_NEAR(r.time_s, expected, 3e-3 * expected);
  EXPECT_LE(r.time_s, 1.0 + t_ramp + 1e-9);  // the ramps' own schedule
  int starts = 0;
  for (const TimeOptimalPoint& p : r.points) starts += p.piece_start ? 1 : 0;
  EXPECT_EQ(starts, 2);

  const std::vector<Pose2> poses{Pose2::Zero(), Pose2(0.01, 0, 0), Pose2(0.03, 0, 0)};
  EXPECT_EQ(timeOptimalTraversalOfPeriods(poses, Twist::Zero(), 0.0, provider).reason, "period_s: must be > 0");
  EXPECT_EQ(timeOptimalTraversalOfPeriods({Pose2::Zero()}, Twist::Zero(), kPeriod, provider).reason, "poses: fewer than 2");
  EXPECT_EQ(timeOptimalTraversalOfPeriods(poses, Twist(std::nan(""), 0, 0), kPeriod, provider).reason,
            "twist_before: not finite");
  EXPECT_EQ(timeOptimalTraversalOfRamps({}, provider).reason, "ramps: empty");
  // Standing still the whole leg: feasible, no time.
  const TimeOptimalResult still =
      timeOptimalTraversalOfPeriods(std::vector<Pose2>(6, Pose2(1, 2, 3)), Twist::Zero(), kPeriod, provider);
  EXPECT_TRUE(still.feasible);
  EXPECT_EQ(still.time_s, 0.0);
}

TEST(TimeOptimal, StartAndEndTwistsSetTheBoundarySpeeds) {
  // A straight line under the worst prism from v0 to at most v1: the closed form.
  const RobotModel model = kiwi_test::ethonModel();
  const LimitsProvider provider(model, limitsConfig(model, LimitMode::kConstantWorst));
  const ConstantLimits& c = provider.constantLimits();
  TimeOptimalParams p;
  p.start_twist = Twist(0.3, 0.0, 0.0);
  p.end_twist = Twist(0.0, 0.5, 0.0);  // only its metric norm counts
  const TimeOptimalResult r = timeOptimalTraversal(straightLine({0, 0}, {2, 0}, 0.0), provider, p);
  ASSERT_TRUE(r.feasible) << r.reason;
  const double expected = trapezoidTime(2.0, 0.3, 0.5, c.linear_speed_mps, c.linear_accel_mps2);
  EXPECT_NEAR(r.time_s, expected, 3e-3 * expected);
  EXPECT_NEAR(r.points.front().sdot, 0.3, 1e-9);
  EXPECT_NEAR(r.points.back().sdot, 0.5, 1e-3);
  // Faster than the robot can brake from within the path: lowered, and said so.
  p.start_twist = Twist(0.9, 0.0, 0.0);
  p.end_twist = Twist::Zero();
  const TimeOptimalResult short_one = timeOptimalTraversal(straightLine({0, 0}, {0.3, 0}, 0.0), provider, p);
  ASSERT_TRUE(short_one.feasible) << short_one.reason;
  EXPECT_TRUE(short_one.start_lowered);
  EXPECT_NEAR(short_one.points.front().sdot, std::sqrt(2.0 * c.linear_accel_mps2 * 0.3), 5e-3);
  p.start_twist = Twist(0.0, std::nan(""), 0.0);
  EXPECT_EQ(timeOptimalTraversal(straightLine({0, 0}, {1, 0}, 0.0), provider, p).reason, "start_twist: not finite");
}

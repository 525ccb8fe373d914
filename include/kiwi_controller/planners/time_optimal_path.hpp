// The time-optimal traversal of a geometric path under the planner limits (ROS-free): the
// yardstick "actual time / optimal time" of the planner benchmark.
//
// Geometry. The path is a pose sequence (x, y, θ) in odom; s is its arc length in the metric
// (x, y, r·θ), so translation, rotation in place and both at once are all regular curves
// (r: TimeOptimalParams::rotation_radius_m, by default the robot's base radius). Along s the
// body twist is q = J(s) ṡ and its rate q̇ = J(s) s̈ + J'(s) ṡ², with
//   J  = [R(θ)ᵀ p'; θ'],
//   J' = [R(θ)ᵀ p'' − θ' S R(θ)ᵀ p'; θ''],   S = [[0, −1], [1, 0]]
// (d/ds R(θ)ᵀ = −θ' S R(θ)ᵀ: the body frame turns under the path's tangent).
//
// Limits. With x = ṡ², u = s̈, each grid point s_i has
//   velocity rows      n·J √x ≤ b                       (LimitsProvider's φ_v: the rim-speed
//                                                       rows in phase mode, the prism in the
//                                                       constant modes, which fits inside them)
//   acceleration rows  (n·J) u ≤ b(q) − (n·J') x,  q = J √x   (φ_a rebuilt at each twist in
//                                                       phase mode: slip, tip-over, torque, with
//                                                       the turning terms; a prism otherwise)
// — linear in u for a given x; b depends on x through q (turning terms ∝ x, torque ∝ √x).
//
// Algorithm (TOPP-RA, Pham & Pham 2018, with the x-dependence of b handled by bisection):
//  1. maximum velocity curve x_max(s_i): the largest x under the velocity rows with a
//     non-empty u-interval (bisection; assumes the admissible x form an interval [0, x_max]);
//  2. controllable sets K_i = [0, k_i] backward from k_N = 0 (the goal at rest): k_i is the
//     largest x ≤ x_max(s_i) with some admissible u and 0 ≤ x + 2 u Δs ≤ k_{i+1} (bisection,
//     same assumption);
//  3. forward from x_0 = 0 with the largest admissible u that keeps x_{i+1} = x_i + 2 u Δs
//     inside K_{i+1};
//  4. time Σ 2 Δs / (√x_i + √x_{i+1}) (exact for constant u on each step).
//
// Executed paths are noisy at the cm level, and a second derivative of raw samples 2 cm apart
// would invent curvatures of tens of 1/m. So: (a) exact repeats are dropped and samples are
// thinned to min_sample_spacing_m (a robot standing still jitters in place); (b) the poses
// are joined as a polyline in (x, y, r·θ); (c) it is fitted by a local cubic with Gaussian
// weights of width σ (LOESS, exact on cubics: straight runs and arcs keep their shape), over
// the chord length of a first such fit (noise makes the raw chord length run ahead of the
// distance driven). σ is smoothing_m, or by default as small as the noise allows: the noise
// is estimated from each sample's residual against a 7-point cubic Savitzky–Golay fit, and
// σ = max(2 cm, 0.6 δ, 2.5 (σ_n² δ)^(1/5)) for sample spacing δ (1 cm of noise on 1 cm steps →
// σ ≈ 17 cm; a clean path → 2 cm). The fit gives the pose and its first two derivatives;
// s-derivatives follow by the chain rule. Where the fitted tangent reverses (a cusp: the
// robot stopped and went back) the path is cut at the farthest sample, and each piece is
// fitted on its own and driven from rest to rest. Features sharper than σ become curves of
// about that radius: the yardstick is then slightly optimistic there.
// The grid step is ds_m, shortened where the tangent turns fast (|J'| Δs ≤ max_tangent_turn
// |J|): the recursion holds J' ṡ² for a whole step, which a corner's 50–100 1/m of |J'|
// would otherwise turn into a spurious stop.
#pragma once

#include "kiwi_controller/planners/planner_limits.hpp"

#include <string>
#include <vector>

namespace kiwi_controller {
namespace planners {

struct TimeOptimalParams {
  double ds_m = 0.02;                  ///< grid step in s (metric (x, y, r·θ)) [m], the longest
  double max_tangent_turn = 0.05;      ///< a step's |J'| Δs / |J| at most this (steps ≥ ds_m / 64)
  double rotation_radius_m = 0.0;      ///< r of the metric [m]; ≤ 0: the model's base radius
  double smoothing_m = 0.0;            ///< Gaussian width of the local cubic fit [m]; 0: from the noise
  double min_sample_spacing_m = 0.01;  ///< raw poses closer than this to the last kept one are dropped [m]
  int bisection_steps = 48;            ///< per bisection in x (relative precision 2^-steps)
};

/// One grid point of the optimal schedule.
struct TimeOptimalPoint {
  double s_m = 0.0;                    ///< arc length from the path's start (metric) [m]
  Pose2 pose = Pose2::Zero();          ///< smoothed pose in odom (θ unwrapped)
  Twist tangent = Twist::Zero();       ///< J(s): body twist per unit ṡ
  Twist tangent_rate = Twist::Zero();  ///< J'(s) = dJ/ds
  double sdot = 0.0;                   ///< ṡ of the optimal schedule [m/s]
  double sdot_max = 0.0;               ///< √x_max: the maximum velocity curve [m/s]
  double sddot = 0.0;                  ///< s̈ on the step to the next point (0 at a piece's end) [m/s²]
  double time_s = 0.0;                 ///< when the schedule passes here [s]
  bool piece_start = false;            ///< first point of the path or of a piece after a cusp
};

struct TimeOptimalResult {
  bool feasible = false;
  std::string reason;                  ///< empty when feasible, else one line
  double time_s = 0.0;                 ///< total optimal time [s]
  double length_m = 0.0;               ///< total arc length (metric) [m]
  double rotation_radius_m = 0.0;      ///< the r used [m]
  double smoothing_m = 0.0;            ///< the fit's width used [m]
  double noise_m = 0.0;                ///< estimated sample noise (per coordinate, metric) [m]
  int pieces = 0;                      ///< parts between cusps (each from rest to rest)
  std::vector<TimeOptimalPoint> points;  ///< all pieces in order; a cusp appears as two points
};

/// The time-optimal traversal of `path_odom` (poses in odom, in driving order) from rest to
/// rest under `limits` (its mode decides phase-space or constant limits).
TimeOptimalResult timeOptimalTraversal(const std::vector<Pose2>& path_odom,
                                       const LimitsProvider& limits,
                                       const TimeOptimalParams& params = TimeOptimalParams());

/// J = [R(θ)ᵀ p'; θ'] for a pose and its derivative along any path parameter.
Twist bodyTangent(const Pose2& pose, const Eigen::Vector3d& dpose);
/// dJ/ds for a pose and its first and second derivatives along the same parameter.
Twist bodyTangentRate(const Pose2& pose, const Eigen::Vector3d& dpose,
                      const Eigen::Vector3d& d2pose);

/// The u = s̈ interval [u_min, u_max] that the limits admit at a point with tangent J,
/// tangent rate J' and x = ṡ²: velocity rows at q = J √x, acceleration rows of φ_a(q).
/// False when it is empty (or a row that u cannot change is violated). `scratch` is
/// overwritten.
bool admissibleSddot(const LimitsProvider& limits, const Twist& tangent, const Twist& tangent_rate,
                     double x, PlannerLimits& scratch, double& u_min, double& u_max);

}  // namespace planners
}  // namespace kiwi_controller

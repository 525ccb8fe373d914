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
//  2. controllable sets K_i = [0, k_i] backward from k_N = |end twist|² (0: the goal at
//     rest): k_i is the largest x ≤ x_max(s_i) with some admissible u and
//     0 ≤ x + 2 u Δs ≤ k_{i+1} (bisection, same assumption);
//  3. forward from x_0 = |start twist|² (at most k_0) with the largest admissible u that
//     keeps x_{i+1} = x_i + 2 u Δs inside K_{i+1};
//  4. time Σ 2 Δs / (√x_i + √x_{i+1}) (exact for constant u on each step).
//
// Two kinds of path. (1) timeOptimalTraversal: any pose sequence, fitted (below). (2)
// timeOptimalTraversalOfPeriods: a leg driven in control periods — each period at one
// constant twist, as the benchmark's kinematic robot follows each command. That staircase
// is no continuous schedule (its twist jumps at every period's start, its path has a kink
// there), so it is replaced by the continuous schedule it stands for: the twist of each
// period at the period's middle, linear in between, from the twist the leg starts with to
// the one it ends with. Its rates are the ones the planner checked, it takes the leg's time
// and its geometry (J, J') follows exactly from the twists, so the optimum over its path is a
// lower bound of the leg's time: actual / optimal ≥ 1 − ε. ε: the grid (≈ 0.2 %) and, in
// phase mode, what a planner gains by checking each rate against φ_a at the period's start
// twist only — the turning terms make the holdable twists a non-convex set, and a straight
// ramp between two twists at the turning reserve leaves φ_a in between (the DWA's phase-mode
// legs on the benchmark: 71 of 73 at ≥ 1.0017; 0.997 and 0.969 on two legs of 35 and 43 s
// that circled at 1–2 rad/s, mid-period up to 14 % faster than φ_a allows there). Fitted to the staircase instead, a 2 cm fit
// sees each kink as a 2 cm bend with a huge J', and a leg that starts and ends turning (the
// DWA's goal check looks at the linear speed only) is made to start and stop at rest: 0.82–
// 0.89 of the leg's time came out "optimal" on the benchmark, 0.96–0.99 with a 6 cm fit.
//
// Fitting. Executed paths are noisy at the cm level, and a second derivative of raw samples
// 2 cm apart would invent curvatures of tens of 1/m. So: (a) exact repeats are dropped and samples are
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
  /// The twists (base_link) at the path's ends: the schedule starts at ṡ = |start_twist| and
  /// ends at any ṡ ≤ |end_twist| (norms in the metric, where |J| = 1; the directions are the
  /// path's). Zero: from rest, to rest. Pieces between cusps meet at rest.
  Twist start_twist = Twist::Zero();
  Twist end_twist = Twist::Zero();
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
  bool start_lowered = false;          ///< |start_twist| exceeded what the path's start can brake from
  std::vector<TimeOptimalPoint> points;  ///< all pieces in order; a cusp appears as two points
};

/// The time-optimal traversal of `path_odom` (poses in odom, in driving order) from rest to
/// rest under `limits` (its mode decides phase-space or constant limits).
TimeOptimalResult timeOptimalTraversal(const std::vector<Pose2>& path_odom,
                                       const LimitsProvider& limits,
                                       const TimeOptimalParams& params = TimeOptimalParams());

/// The constant body twist that takes `from` to `to` in `dt_s` (the inverse of integrateTwist,
/// for a turn |Δθ| < π within the period).
Twist periodTwist(const Pose2& from, const Pose2& to, double dt_s);

/// A stretch of a continuous schedule: from `start`, the body twist goes linearly from `from`
/// to `to` over `duration_s` (constant rate (to − from) / duration_s).
struct TwistRamp {
  Pose2 start = Pose2::Zero();
  Twist from = Twist::Zero();
  Twist to = Twist::Zero();
  double duration_s = 0.0;
};

/// The pose `t_s` into a ramp (`substeps` steps of integrateTwist at their middle twists).
Pose2 rampPose(const TwistRamp& ramp, double t_s, int substeps = 16);

/// A leg driven in control periods as the continuous schedule it stands for. `poses[k]` at
/// k·period_s, each period at a constant body twist c_k (what the kinematic robot does with
/// each command; periodTwist recovers it exactly), `twist_before` = c_0 held before poses[0].
/// The schedule has twist c_k in the middle of period k and is linear in between, so its
/// rates are (c_k − c_{k−1}) / period — the ones a planner checks against φ_a(c_{k−1}); it
/// starts at (c_0 + c_1)/2, holds c_N over the last half period, lasts the leg's time N·period
/// and passes through the staircase's middle pose of each period (each ramp starts there;
/// between them it leaves the staircase's path by O(|Δc|·period²), about a mm). The staircase
/// itself is no continuous schedule: its twist jumps at every period's start. Empty when
/// period_s ≤ 0 or fewer than 2 poses.
std::vector<TwistRamp> continuousScheduleOfPeriods(const std::vector<Pose2>& poses, const Twist& twist_before,
                                                   double period_s);

/// The time-optimal traversal of the path of a ramp schedule, with its geometry exact from the
/// twists (no fit): J = q/ṡ and J' = (q̇ − J s̈)/ṡ², s̈ = ⟨q, q̇⟩/ṡ, ṡ = |q| (metric). Where q
/// passes through 0 the path is cut (a stop or cusp: pieces meet at rest). From ṡ = |first
/// from| to at most |last to|. Uses ds_m, max_tangent_turn, rotation_radius_m and
/// bisection_steps of `params`; its fit and end-twist fields do not apply. The schedule itself
/// is one traversal of that path, so the result is at most its duration — up to the TOPP grid
/// (≈ 0.2 %) and, in phase mode, φ_a changing with q along a ramp (see the top of this file).
TimeOptimalResult timeOptimalTraversalOfRamps(const std::vector<TwistRamp>& ramps, const LimitsProvider& limits,
                                              const TimeOptimalParams& params = TimeOptimalParams());

/// The benchmark's yardstick for a leg driven in control periods:
/// timeOptimalTraversalOfRamps(continuousScheduleOfPeriods(poses, twist_before, period_s)).
/// actual / optimal ≥ 1 − ε for the leg's own schedule, ε the two terms above. (Fitted to the
/// raw staircase instead, timeOptimalTraversal sees a kink at every period's start and a
/// start and end at rest, and makes the optimum slower than the schedule.)
TimeOptimalResult timeOptimalTraversalOfPeriods(const std::vector<Pose2>& poses, const Twist& twist_before,
                                                double period_s, const LimitsProvider& limits,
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

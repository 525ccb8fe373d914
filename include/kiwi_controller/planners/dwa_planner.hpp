// Dynamic window approach over the robot's direction-dependent limits (ROS-free).
//
// The window is the set of twists reachable within one control period dt:
//     W = { q : (q − q_m)/dt ∈ φ_a(q_m) } ∩ φ_v
// — the acceleration polytope at the measured twist q_m, scaled by dt and moved to q_m,
// intersected with the velocity polytope; a convex polytope, not an axis-aligned box.
// Samples: a grid over W's bounding box (vertex enumeration) keeping only the points that
// satisfy every half-space, plus W's vertices (the extreme twists, where a kiwi robot is
// fastest with ω ≠ 0 — Thesis 1). Each sample is held constant over the horizon (body
// frame → odom, exact arcs) and scored by goal progress, clearance to the latest scan
// points and speed; samples whose footprint would come within the safety margin of a
// point are rejected. The proportional brake of the measured twist (same arc, slower) is
// always a candidate, judged by its stop alone, and the command when nothing is admissible.
#pragma once

#include "kiwi_controller/planners/planner_limits.hpp"

#include <Eigen/Core>

#include <vector>

namespace kiwi_controller {
namespace planners {

struct DwaParams {
  double control_period_s = 0.1;   ///< dt of the window [s]
  double horizon_s = 1.6;          ///< forward simulation of each sample [s]
  double sim_step_s = 0.1;         ///< collision-check step along a sample [s]
  int samples_vx = 11, samples_vy = 11, samples_w = 7;  ///< grid over the window's box
  double robot_radius_m = 0.40;    ///< footprint circle
  double safety_margin_m = 0.08;   ///< extra clearance every sample must keep at speed [m]
  /// The margin at a crawl: it grows linearly from this at rest to safety_margin_m at
  /// margin_speed_mps. Not above the global path's slack (globalPathRadius: 0.03 m), so the
  /// DWA can follow the global path through every gap the path takes [m].
  double crawl_margin_m = 0.03;
  double margin_speed_mps = 0.5;   ///< linear speed at which the full margin applies [m/s]
  double clearance_cap_m = 0.60;   ///< clearances beyond this score the same [m]
  double weight_progress = 1.0;    ///< per m/s of approach speed to the goal
  double weight_clearance = 0.3;   ///< per (clearance / cap)
  double weight_speed = 0.2;       ///< per m/s of linear speed
  double weight_overspeed = 3.0;   ///< per m/s above the speed that can still stop at the goal
  /// Per rad/s of |ω|: a holonomic robot needs no turning to get anywhere, and turning at
  /// speed costs friction (ω × v); without it the robot may spin up into twists where no
  /// rate keeps the wheels gripping.
  double weight_rotation = 0.05;
  /// With DwaInput::facing (a laser with a blind sector): per m/s of the linear speed's
  /// component along +x (the laser's side), so the robot looks where it drives.
  double weight_facing = 0.3;
  /// Fraction of the linear deceleration reserve (the smallest over directions at the
  /// measured twist) the approach-speed cap assumes.
  double braking_fraction = 0.7;
  /// Braking-time margin: a sample is admissible when the footprint stays clear along its
  /// path for one period plus braking_margin × its proportional braking time (the twist
  /// scaled down along −q at the largest rate φ_a allows keeps the same arc).
  double braking_margin = 1.6;
  double max_check_time_s = 6.0;   ///< cap of the collision check along a sample [s]
  double goal_tolerance_m = 0.15;
  double stopped_speed_mps = 0.05; ///< the goal counts as reached below this speed
};

/// Empty when valid, else one line naming the field.
std::string validate(const DwaParams& params);

struct DwaInput {
  Pose2 pose = Pose2::Zero();             ///< base_link in odom
  Eigen::Vector2d goal_xy{0.0, 0.0};      ///< odom [m]
  const PlannerLimits* limits = nullptr;  ///< φ_v and φ_a at the measured twist
  const std::vector<Eigen::Vector2d>* obstacles_base = nullptr;  ///< scan points, base_link
  /// Following a path: goal_xy is a waypoint (the carrot), the robot stops only at the end.
  /// false = goal_xy is never "reached" and the approach speed is capped by stop_distance_m.
  bool final_goal = true;
  /// Distance left to the stop [m] (along the path) for the approach-speed cap; < 0 = the
  /// straight distance to goal_xy.
  double stop_distance_m = -1.0;
  /// The laser does not see all around (weight_facing applies).
  bool facing = false;
};

struct DwaSample {
  Twist twist = Twist::Zero();
  double score = 0.0;
  double clearance_m = 0.0;  ///< smallest footprint clearance along the horizon
  bool admissible = false;   ///< keeps the safety margin
};

struct DwaResult {
  Twist command = Twist::Zero();
  bool found = false;         ///< an admissible sample was chosen
  bool goal_reached = false;  ///< within tolerance and (nearly) stopped: command = slowest
  bool braking = false;       ///< no sample admissible: command = brakingTwist (same arc)
  /// No twist satisfies both sets (the measured twist is far outside, e.g. turning faster
  /// than the friction allows at that speed): the command is the twist whose rate violates
  /// φ_a's rows least (all rows relaxed by the same smallest amount), closest to q_m.
  bool window_empty = false;
  double window_relaxation_mps2 = 0.0;  ///< that amount [rate units]; 0 when not empty
  double braking_decel_mps2 = 0.0;  ///< what the approach-speed cap assumed this cycle
  int samples_inside = 0;     ///< samples inside the window
  int samples_admissible = 0;
  Eigen::Vector3d window_min = Eigen::Vector3d::Zero(), window_max = Eigen::Vector3d::Zero();
  std::vector<Pose2> best_path;  ///< odom poses of the chosen sample along the horizon
};

class DwaPlanner {
 public:
  explicit DwaPlanner(const DwaParams& params);
  /// One planning cycle. `samples` (optional) receives every sample scored.
  void plan(const DwaInput& input, DwaResult& result, std::vector<DwaSample>* samples = nullptr);
  const DwaParams& params() const { return params_; }
  /// The window as a half-space set in twist coordinates (for tests and display).
  static void buildWindow(const PlannerLimits& limits, double dt_s, HalfSpaceSet& window);
  /// The measured twist scaled down by the largest rate along −q_m that φ_a(q_m) allows over
  /// dt (the same arc, slower): a candidate judged by its stop alone, and the command when
  /// no sample is admissible.
  static Twist brakingTwist(const PlannerLimits& limits, double dt_s);

 private:
  /// `braking_only`: admissible when the stop from q is clear (not the whole horizon).
  void scoreSample(const Twist& q, const PlannerLimits& limits, const Eigen::Vector2d& goal_base,
                   double goal_distance_m, double current_clearance_m, double stop_speed_mps,
                   DwaSample& out, bool braking_only = false) const;

  DwaParams params_;
  std::vector<Eigen::Vector2d> near_points_;
  std::vector<Twist> candidates_;
  bool facing_ = false;
};

}  // namespace planners
}  // namespace kiwi_controller

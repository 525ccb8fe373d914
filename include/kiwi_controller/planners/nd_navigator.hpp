// MRPT 2.5 reactive navigation (CReactiveNavigationSystem + CHolonomicND over one
// CPTG_Holo_Blend) driving a kiwi robot through plain callbacks (ROS-free).
//
// Live limits. Every navigation step the PTG's V_MAX, W_MAX and T_ramp_max (bound into its
// expr_V / expr_W / expr_T_ramp by MRPT) are set from the robot's limits:
//  * expr_V(dir) is the exact linear-speed reserve of the velocity polytope φ_v along the
//    body directions the command sweeps — from `dir` (at issue) towards 0 (as the heading
//    turns to face the motion) — with ω = sgn(dir)·W_MAX, capped by V_MAX. φ_v is constant,
//    so its rows are compiled into the expression once;
//  * W_MAX = angular_fraction × the pure-rotation reserve of φ_v;
//  * T_ramp_max = the longest ramp any path direction needs so that its blend rate
//    (q_target(dir) − q_measured)/T lies inside φ_a at the measured twist (MRPT compiles the
//    expressions once and binds only dir, V_MAX, W_MAX, T_ramp_max, so the direction-
//    dependent acceleration reserve enters as this per-step maximum). Never zero.
//
// Holonomic command → body twist (HoloCommandFollower, evaluated every control period):
// a CVehicleVelCmd_Holo{vel, dir_local, ramp_time, rot_speed} issued at t0, heading θ0,
// with the robot's velocity u0 (odom) and ω0, asks for the odom velocity
// u_f = vel·(cos(θ0 + dir_local), sin(θ0 + dir_local)) reached by a linear blend over
// ramp_time, u(t) = u0 + min(1, (t − t0)/ramp_time)·(u_f − u0), and for a turn towards the
// heading θ0 + dir_local at up to |rot_speed|, ω(t) = ω0 + min(1, (t − t0)/ramp_time)·(ω_f − ω0)
// with ω_f = sgn(e)·min(|rot_speed|, |e|/ramp_time), e the remaining heading error (it slows
// down before aligning instead of stopping dead at 1° as MRPT's simulator does). The body
// twist is (R(−θ(t))·u(t), ω(t)), scaled into φ_v if it is outside (a guard; with the
// PTG limits above it is inside). Then the step from the measured twist q_m (the limits'
// measured_twist) is scaled into the acceleration space: q = q_m + s·(q − q_m) with the
// largest s ≤ 1 such that (q − q_m)/period ∈ φ_a(q_m) — as the DWA's window — so the
// per-period rate never leaves φ_a whatever the blend, the turn or the rotating body frame
// ask for (counted in rateScalings()). When the zero rate itself is outside φ_a (turning
// too fast for the friction), s is the nearest scale of that step inside φ_a, if any.
#pragma once

#include "kiwi_controller/planners/contact_guard.hpp"
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/planners/planner_limits.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace planners {

struct NdParams {
  double robot_radius_m = 0.35;
  /// Added to the footprint radius the PTG checks against, where the way is wide enough
  /// (0.08 grazed obstacles on the full stack: the robot lags MRPT's predicted path).
  double safety_margin_m = 0.15;
  /// The least margin: where the way ahead is narrower (a door), the PTG's shape shrinks
  /// to fit it, down to this. At most the global path's clearance beyond the footprint
  /// (globalPathRadius: 0.03 m), else ND sees passages the global path leads through as
  /// closed and stops at their waypoint (docs/planners.md, ND).
  double min_safety_margin_m = 0.03;
  /// The PTG's shape is never wider than the clearance of the path within ref_distance_m
  /// ahead (scan and memory points) less this, nor narrower than footprint + min margin.
  double passage_slack_m = 0.03;
  double ref_distance_m = 3.0;     ///< PTG range / ND's D_max [m]
  int num_paths = 61;              ///< PTG directions
  double speed_cap_mps = 1.5;      ///< V_MAX: the PTG's global linear speed cap
  double angular_fraction = 0.15;  ///< W_MAX as a fraction of φ_v's pure-rotation reserve
  double velocity_margin = 0.98;   ///< expr_V stays this fraction inside φ_v
  double speed_floor_mps = 0.05;   ///< expr_V never below (limits are never zero)
  double t_ramp_min_s = 0.2;
  double t_ramp_cap_s = 4.0;
  /// Each PTG path ramps in the time its own target needs at φ_a's rate (expr_T_ramp per
  /// direction), else every path takes the slowest direction's ramp (T_ramp_max). Off by
  /// default: 1.15–1.37 × the time-optimal traversal instead of 1.44–1.86, but 2 contacts
  /// in one benchmark row (docs/planners.md, ND).
  bool direction_ramps = false;
  int sweep_samples = 4;           ///< body directions between dir and 0 checked by expr_V
  double goal_tolerance_m = 0.15;
  double control_period_s = 0.1;   ///< cmd_vel period: the rate (q − q_m)/period is kept inside φ_a
  double obstacle_max_age_s = 0.5; ///< older scans stop the robot
  double secure_distance_start = 0.05, secure_distance_end = 0.20;  ///< normalised, MRPT's
  /// Clearance beyond the footprint that a command's braking path keeps from every scan
  /// point (else the robot stops instead): laser noise and the control period's sampling.
  double stop_clearance_m = 0.05;
  /// Every command through a ContactGuard (contact_guard.hpp): the approach speed towards
  /// each scan point low enough to stop short of footprint + guard_clearance_m, braking at
  /// guard_braking_fraction of φ_a's least linear rate after one control period.
  bool contact_guard = true;
  double guard_clearance_m = 0.02;
  double guard_braking_fraction = 0.5;
  /// Waypoints (navigateWaypoints): an intermediate one counts as reached when the robot
  /// passes this close; MRPT's multitarget_look_ahead (later waypoints also given to ND).
  double waypoint_reached_m = 0.4;
  int waypoint_look_ahead = 0;
  /// Recovery along the global path: when the robot has not advanced `stuck_progress_m` along
  /// the path for `stuck_time_s`, or MRPT ends in an error, the navigator leaves MRPT and
  /// drives the path itself (a carrot `recovery_lookahead_m` ahead, at most
  /// `recovery_speed_mps`, under the contact guard and the rate limit) for
  /// `recovery_distance_m`, then hands back to MRPT. After `max_recoveries` per goal: error.
  double stuck_time_s = 8.0;
  double stuck_progress_m = 0.25;
  double recovery_distance_m = 1.5;
  double recovery_lookahead_m = 0.5;
  double recovery_speed_mps = 0.3;
  int max_recoveries = 3;
  /// MRPT's time loggers (the navigator's profiler, its PTG/holonomic time log and its delays
  /// logger, which prints a report table whenever a navigator is destroyed): off unless asked.
  bool mrpt_time_log = false;
};

std::string validate(const NdParams& params);
/// The contact guard's parameters from ND's (footprint, guard clearance and braking, period).
ContactGuardParams contactGuardParams(const NdParams& params);

/// The robot as the navigator sees it (all times in seconds on one clock — sim or ROS).
struct NdRobotCallbacks {
  std::function<double()> now_s;
  /// Pose in odom and body twist; false when unknown.
  std::function<bool(Pose2& pose, Twist& body_twist, double& stamp_s)> pose_and_twist;
  /// Obstacle points in base_link; false when none has arrived.
  std::function<bool(std::vector<Eigen::Vector2d>& points_base, double& stamp_s)> obstacles;
};

/// A CVehicleVelCmd_Holo turned into body twists over time (see the file comment).
class HoloCommandFollower {
 public:
  struct Command {
    double vel_mps = 0.0, dir_local_rad = 0.0, ramp_time_s = 0.0, rot_speed_radps = 0.0;
  };
  void issue(const Command& cmd, double now_s, const Pose2& pose, const Twist& body_twist);
  /// Body twist at `now_s` with the robot at `pose`; scaled into `velocity_space` if outside,
  /// then (when `limits` is given) limitStep().
  Twist twist(double now_s, const Pose2& pose, const HalfSpaceSet& velocity_space,
              const PlannerLimits* limits = nullptr, double period_s = 0.1);
  /// `q`'s step from limits.measured_twist scaled into period_s·φ_a(limits.measured_twist).
  Twist limitStep(Twist q, const PlannerLimits& limits, double period_s);
  bool active() const { return active_; }
  /// A stop (vel 0, rot_speed 0) is being followed: the body twist at issue scaled to zero
  /// over ramp_time (proportional braking, on the arc the robot was on).
  bool isStop() const { return active_ && cmd_.vel_mps == 0.0 && cmd_.rot_speed_radps == 0.0; }
  /// When the stop being followed reaches zero; +inf when the command is not a stop.
  double stopEndTime() const;
  const Command& command() const { return cmd_; }
  int guardScalings() const { return guard_scalings_; }
  int rateScalings() const { return rate_scalings_; }
  int rateInfeasible() const { return rate_infeasible_; }

 private:
  Command cmd_;
  bool active_ = false;
  double t0_ = 0.0;
  Eigen::Vector2d u0_ = Eigen::Vector2d::Zero(), uf_ = Eigen::Vector2d::Zero();
  double w0_ = 0.0, heading_target_ = 0.0;
  Twist q0_ = Twist::Zero();  ///< body twist at issue
  int guard_scalings_ = 0;
  int rate_scalings_ = 0;
  int rate_infeasible_ = 0;
};

/// Linear-speed reserve used by expr_V (the same formula, evaluated in C++).
double ndVelocityAlongDirection(const HalfSpaceSet& velocity_space, double dir_rad, double w_max,
                                double v_max, const NdParams& params);
/// The expr_V text for `velocity_space` (symbols dir, V_MAX, W_MAX).
std::string ndVelocityExpression(const HalfSpaceSet& velocity_space, const NdParams& params);

/// What MRPT decided at the last navigation step that issued a motion command: the command,
/// the speed its PTG path assumes (expr_V at its direction, before MRPT scales the command),
/// and that path in odom from the pose of that step — MRPT's prediction, which the follower
/// is meant to execute.
struct NdDecision {
  bool valid = false;
  double time_s = 0.0;
  Pose2 pose = Pose2::Zero();
  Twist twist = Twist::Zero();
  HoloCommandFollower::Command command;
  double ptg_speed_mps = 0.0;
  double t_ramp_s = 0.0;
  int path_index = -1;
  std::vector<Pose2> predicted_path;  ///< PTG path every 0.05 s, odom
  /// The command's braking path was not clear: the robot was stopped instead.
  bool guard_stopped = false;
};

class NdNavigator {
 public:
  /// `velocity_space` is the robot's constant φ_v; it is compiled into expr_V.
  NdNavigator(const NdParams& params, const HalfSpaceSet& velocity_space, const NdRobotCallbacks& robot);
  ~NdNavigator();
  NdNavigator(const NdNavigator&) = delete;
  NdNavigator& operator=(const NdNavigator&) = delete;

  /// The latest limits (φ_a at the measured twist); applied at the next step().
  void setLimits(const PlannerLimits& limits);
  void navigate(const Pose2& goal);
  /// Follows a path to `final_goal_odom` through MRPT's waypoint navigation
  /// (CWaypointsNavigator): `waypoints_odom` are the path's points in order (odom); the
  /// part behind the robot (up to its nearest point on the path) is dropped, a point
  /// within goal_tolerance_m of the goal is the goal, and the goal comes last. MRPT skips
  /// to any later waypoint it sees a free way to, never past the goal, which it must reach
  /// (state kReached then, as with navigate()). Called again while navigating (a replan),
  /// the new sequence replaces the old one without stopping the robot.
  void navigateWaypoints(const std::vector<Eigen::Vector2d>& waypoints_odom, const Pose2& final_goal_odom);
  /// Index of the waypoint being headed for in the sequence given to MRPT (the goal is the
  /// last, waypointCount() − 1); −1 when not following a path or before the first step.
  int waypointIndex() const;
  int waypointCount() const;
  bool followingPath() const { return following_path_; }
  const NdParams& params() const { return params_; }
  void cancel();
  /// One navigation step (MRPT's navigationStep) at the navigator's rate.
  void step();
  /// The body twist to send now (every control period).
  Twist command();

  enum class State { kIdle, kNavigating, kReached, kStaleObstacles, kError };
  State state() const { return state_; }
  std::string status() const;
  /// The PTG limits set at the last step: V_MAX [m/s], W_MAX [rad/s], T_ramp_max [s].
  double vMax() const { return v_max_; }
  double wMax() const { return w_max_; }
  double tRampMax() const { return t_ramp_max_; }
  /// The PTG's robot radius set at the last step (footprint + a margin fitted to the way ahead).
  double shapeRadius() const { return shape_radius_; }
  const HoloCommandFollower& follower() const { return follower_; }
  const NdDecision& lastDecision() const { return decision_; }
  /// Commands replaced by a stop because their braking path was not clear.
  int guardStops() const { return guard_stops_; }
  /// Recoveries along the global path started for the current goal, and in all.
  int recoveriesThisGoal() const { return recoveries_; }
  int recoveries() const { return recoveries_total_; }
  /// Commands the contact guard slowed towards an obstacle.
  int contactGuardLimits() const { return guard_.limitedCount(); }
  /// Steps at which MRPT kept the previous command (PTG continuation, "NOP"); 0 by design.
  int continuations() const;
  /// Proportional braking time from `q` at the current φ_a, clamped to the ramp limits.
  double brakingTime(const Twist& q) const;
  /// The shortest ramp T with (target − q_m)/T inside φ_a(q_m), within [t_ramp_min_s, t_ramp_cap_s].
  double rampTimeTo(const Twist& target) const;
  /// The ramp MRPT uses for path k (its expr_T_ramp) at the last step.
  double pathRamp(int k) const { return path_ramp_s_.at(k); }

 private:
  void useRobotClock();
  void recordDecision();
  bool brakingPathClear(double hold_s);
  void startWaypoints();
  /// Arc length of the robot's nearest point on the path (its points, then the goal) [m].
  double pathPosition(const Eigen::Vector2d& robot) const;
  /// The path's point at arc length `s_m` (the goal beyond its end).
  Eigen::Vector2d pathPoint(double s_m) const;
  /// Progress along the path, stuck detection and the recovery's hand-back; true while the
  /// recovery drives (MRPT is not stepped).
  bool superviseProgress(double now_s);
  void beginRecovery(double now_s, const std::string& why);
  Twist recoveryTwist(const Pose2& pose) const;
  std::size_t firstWaypointAhead(const Eigen::Vector2d& robot) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  NdParams params_;
  HalfSpaceSet velocity_space_;
  PlannerLimits limits_;
  bool have_limits_ = false;
  NdRobotCallbacks robot_;
  HoloCommandFollower follower_;
  State state_ = State::kIdle;
  Pose2 goal_ = Pose2::Zero();
  bool have_goal_ = false;
  std::vector<Eigen::Vector2d> path_;  ///< the path of navigateWaypoints()
  bool following_path_ = false;
  std::size_t path_sent_ = 0;
  double v_max_ = 0.0, w_max_ = 0.0, t_ramp_max_ = 0.0;
  std::vector<double> path_ramp_s_;  ///< per PTG path: the ramp its own target needs (expr_T_ramp)
  std::string ramp_expression_;      ///< expr_T_ramp: a lookup of path_ramp_s_ by dir
  double shape_radius_ = 0.0;
  double fittedShapeRadius();
  std::vector<Eigen::Vector2d> shape_points_;
  std::string last_error_;
  NdDecision decision_;
  int guard_stops_ = 0;
  double last_step_s_ = -1e9;
  std::vector<Eigen::Vector2d> obstacles_odom_;
  std::vector<double> allowed_sq_;
  bool recovering_ = false;
  int recoveries_ = 0, recoveries_total_ = 0;
  double progress_best_m_ = 0.0, progress_time_s_ = 0.0, recovery_end_m_ = 0.0;
  std::string recovery_reason_;
  ContactGuard guard_;
  std::vector<Eigen::Vector2d> guard_points_;
  friend struct NdRobotInterface;
};

/// Adapter for runEpisode: one NdNavigator on the episode's clock, a navigation step
/// every `nav_period_s`, the command follower every control period.
class NdPlannerStep {
 public:
  NdPlannerStep(const RobotModel& model, const NdParams& params, double nav_period_s = 0.2);
  /// A path from `from` to `goal` (the episode's frame); false when there is none.
  using PathProvider = std::function<bool(const Pose2& from, const Pose2& goal, std::vector<Eigen::Vector2d>& path)>;
  /// Each goal is then followed along the provider's path (navigateWaypoints), asked again
  /// every `replan_period_s` (0: once per goal); without a path ND heads for the goal alone.
  void setPathProvider(PathProvider provider, double replan_period_s = 0.0);
  PlannerStep step();
  NdNavigator& navigator() { return *nav_; }
  int pathsFed() const { return paths_fed_; }

 private:
  NdParams params_;
  double nav_period_s_;
  HalfSpaceSet velocity_space_;
  std::unique_ptr<NdNavigator> nav_;
  // Latest inputs, read by the callbacks.
  double now_s_ = 0.0;
  Pose2 pose_ = Pose2::Zero();
  Twist twist_ = Twist::Zero();
  std::vector<Eigen::Vector2d> points_;
  double points_stamp_s_ = -1e9;
  double last_nav_s_ = -1e9;
  PathProvider path_provider_;
  double replan_period_s_ = 0.0;
  double last_plan_s_ = -1e9;
  int paths_fed_ = 0;
  std::vector<Eigen::Vector2d> path_;
  void plan(const Pose2& goal);
};

}  // namespace planners
}  // namespace kiwi_controller

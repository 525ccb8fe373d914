#include "kiwi_controller/planners/nd_navigator.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <mrpt/config/CConfigFileMemory.h>
#include <mrpt/core/Clock.h>
#include <mrpt/expr/CRuntimeCompiledExpression.h>
#include <mrpt/kinematics/CVehicleVelCmd_Holo.h>
#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/nav/holonomic/CHolonomicND.h>
#include <mrpt/nav/reactive/CReactiveNavigationSystem.h>
#include <mrpt/nav/reactive/CRobot2NavInterface.h>
#include <mrpt/nav/reactive/TWaypoint.h>
#include <mrpt/nav/tpspace/CPTG_Holo_Blend.h>
#include <mrpt/system/datetime.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

namespace kiwi_controller {
namespace planners {

namespace {
constexpr double kPi = 3.14159265358979323846;

double wrapPi(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  return a - kPi;
}
double sgn(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

// MRPT keeps V_MAX, W_MAX, T_ramp_max protected and offers no setter; a pointer to a
// protected member, formed inside a derived class, reaches them on any CPTG_Holo_Blend.
struct HoloBlendAccess : mrpt::nav::CPTG_Holo_Blend {
  static double& vMax(mrpt::nav::CPTG_Holo_Blend& p) { return p.*(&HoloBlendAccess::V_MAX); }
  static double& wMax(mrpt::nav::CPTG_Holo_Blend& p) { return p.*(&HoloBlendAccess::W_MAX); }
  static double& tRampMax(mrpt::nav::CPTG_Holo_Blend& p) { return p.*(&HoloBlendAccess::T_ramp_max); }
  static mrpt::expr::CRuntimeCompiledExpression& exprTRamp(mrpt::nav::CPTG_Holo_Blend& p) {
    return p.*(&HoloBlendAccess::m_expr_T_ramp);
  }
  static double& exprDir(mrpt::nav::CPTG_Holo_Blend& p) { return p.*(&HoloBlendAccess::m_expr_dir); }
};

// expr_T_ramp as a lookup of the path's own ramp: `dir` is always one of the PTG's path
// directions (index2alpha), so a balanced tree of comparisons at the midpoints between
// them picks T<k> exactly. Variables, not a function: MRPT only passes plain function
// pointers to exprtk, which cannot reach a navigator's table.
std::string rampLookupExpression(int first, int last, int num_paths) {
  if (first == last) return "T" + std::to_string(first);
  const int mid = (first + last) / 2;
  // Between path mid and mid + 1: alpha(k) = π(−1 + (2k + 1)/n).
  const double split = kPi * (-1.0 + 2.0 * (mid + 1.0) / num_paths);
  return "if(dir < " + formatNumber(split, 12) + ", " + rampLookupExpression(first, mid, num_paths) + ", " +
         rampLookupExpression(mid + 1, last, num_paths) + ")";
}

// MRPT compiles expr_T_ramp in the PTG's initialisation: (re)compile the lookup after it.
void useRampLookup(mrpt::nav::CPTG_Holo_Blend& ptg, const std::string& text, std::vector<double>& ramps) {
  mrpt::expr::CRuntimeCompiledExpression& expr = HoloBlendAccess::exprTRamp(ptg);
  if (expr.is_compiled() && expr.get_original_expression() == text) return;
  std::map<std::string, double*> symbols{{"dir", &HoloBlendAccess::exprDir(ptg)}};
  for (std::size_t k = 0; k < ramps.size(); ++k) symbols["T" + std::to_string(k)] = &ramps[k];
  expr.register_symbol_table(symbols);
  expr.compile(text, {}, "expr_T_ramp (path ramps)");
}
}  // namespace

std::string validate(const NdParams& p) {
  std::ostringstream out;
  if (!(p.robot_radius_m > 0.0)) out << "nd/robot_radius_m: must be > 0";
  else if (!(p.ref_distance_m > p.robot_radius_m)) out << "nd/ref_distance_m: must exceed robot_radius_m";
  else if (p.num_paths < 9) out << "nd/num_paths: must be >= 9";
  else if (!(p.speed_cap_mps > p.speed_floor_mps && p.speed_floor_mps > 0.0)) out << "nd/speed_cap_mps: must exceed speed_floor_mps = " << p.speed_floor_mps << ", which must be > 0";
  else if (!(p.angular_fraction > 0.0 && p.angular_fraction < 1.0)) out << "nd/angular_fraction: must be in (0, 1)";
  else if (!(p.t_ramp_min_s > 0.0 && p.t_ramp_cap_s > p.t_ramp_min_s)) out << "nd/t_ramp_min_s, t_ramp_cap_s: need cap > min > 0";
  else if (!(p.obstacle_max_age_s > 0.0)) out << "nd/obstacle_max_age_s: must be > 0";
  else if (p.sweep_samples < 1) out << "nd/sweep_samples: must be >= 1";
  else if (!(p.stop_clearance_m >= 0.0)) out << "nd/stop_clearance_m: must be >= 0";
  else if (!(p.min_safety_margin_m >= 0.0 && p.min_safety_margin_m <= p.safety_margin_m)) out << "nd/min_safety_margin_m: must be in [0, safety_margin_m = " << p.safety_margin_m << "]";
  else if (!(p.passage_slack_m >= 0.0)) out << "nd/passage_slack_m: must be >= 0";
  else if (!(p.waypoint_reached_m > 0.0)) out << "nd/waypoint_reached_m: must be > 0";
  else if (p.waypoint_look_ahead < 0) out << "nd/waypoint_look_ahead: must be >= 0";
  else if (!(p.guard_clearance_m >= 0.0)) out << "nd/guard_clearance_m: must be >= 0";
  else if (!(p.stuck_time_s > 0.0)) out << "nd/stuck_time_s: must be > 0";
  else if (!(p.stuck_progress_m > 0.0)) out << "nd/stuck_progress_m: must be > 0";
  else if (!(p.recovery_distance_m > 0.0)) out << "nd/recovery_distance_m: must be > 0";
  else if (!(p.recovery_lookahead_m > 0.0)) out << "nd/recovery_lookahead_m: must be > 0";
  else if (!(p.recovery_speed_mps > 0.0)) out << "nd/recovery_speed_mps: must be > 0";
  else if (p.max_recoveries < 0) out << "nd/max_recoveries: must be >= 0";
  else if (!(p.guard_braking_fraction > 0.0 && p.guard_braking_fraction <= 1.0)) out << "nd/guard_braking_fraction: must be in (0, 1]";
  return out.str();
}

ContactGuardParams contactGuardParams(const NdParams& p) {
  return ContactGuardParams{p.robot_radius_m, p.guard_clearance_m, p.guard_braking_fraction, p.control_period_s};
}

// ---- Command follower ------------------------------------------------------------------

void HoloCommandFollower::issue(const Command& cmd, double now_s, const Pose2& pose, const Twist& body_twist) {
  cmd_ = cmd;
  active_ = true;
  t0_ = now_s;
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  u0_ = Eigen::Vector2d(c * body_twist.x() - s * body_twist.y(), s * body_twist.x() + c * body_twist.y());
  w0_ = body_twist.z();
  q0_ = body_twist;
  heading_target_ = pose.z() + cmd.dir_local_rad;
  uf_ = cmd.vel_mps * Eigen::Vector2d(std::cos(heading_target_), std::sin(heading_target_));
}

double HoloCommandFollower::stopEndTime() const {
  if (!isStop()) return std::numeric_limits<double>::infinity();
  return t0_ + std::max(cmd_.ramp_time_s, 1e-3);
}

Twist HoloCommandFollower::twist(double now_s, const Pose2& pose, const HalfSpaceSet& velocity_space,
                                 const PlannerLimits* limits, double period_s) {
  if (!active_) return Twist::Zero();
  const double ramp = std::max(cmd_.ramp_time_s, 1e-3);
  // The twist is held for the coming period: the blend at its midpoint gives the mean
  // velocity over it, so the poses at the period ends lie on the PTG's path. (At `now_s`
  // itself the first period after each command repeated the measured twist: with a
  // command every second period the robot blended — and braked — at half the rate.)
  const double t_mid = now_s + 0.5 * std::max(period_s, 0.0);
  const double f = std::clamp((t_mid - t0_) / ramp, 0.0, 1.0);
  Twist q;
  if (isStop()) {
    // A stop scales the body twist down (proportional braking): it stays on the arc it
    // was on, at the constant rate −q0/ramp that the braking time was chosen for. Blending
    // the odom velocity instead would add ω × v to the body rate, which the rate check
    // then cuts, braking slower than planned.
    q = (1.0 - f) * q0_;
  } else {
    const Eigen::Vector2d u = u0_ + f * (uf_ - u0_);
    const double err = wrapPi(heading_target_ - pose.z());
    const double wf = sgn(err) * std::min(std::abs(cmd_.rot_speed_radps), std::abs(err) / ramp);
    const double w = w0_ + f * (wf - w0_);
    // The body turns while the twist is held: the odom velocity u at mid-period.
    const double th = pose.z() + 0.5 * w * std::max(period_s, 0.0);
    const double c = std::cos(th), s = std::sin(th);
    q = Twist(c * u.x() + s * u.y(), -s * u.x() + c * u.y(), w);
  }
  const RayResult r = castRay(velocity_space, q);
  if (r.scale < 1.0) {
    q *= r.scale;
    ++guard_scalings_;
  }
  return limits ? limitStep(q, *limits, period_s) : q;
}

Twist HoloCommandFollower::limitStep(Twist q, const PlannerLimits& limits, double period_s) {
  if (!(period_s > 0.0)) return q;
  // The step from the measured twist, as a rate over one period, into φ_a(q_m).
  const Twist& qm = limits.measured_twist;
  const Eigen::Vector3d rate = (q - qm) / period_s;
  if (rate.norm() <= 1e-12) return q;
  const HalfSpaceSet& a = limits.acceleration_space;
  const RayResult ra = castRay(a, rate);
  double lower = 0.0;  // the ray is inside φ_a for t in [lower, ra.scale]
  for (int i = 0; i < a.size; ++i) {
    const double nr = a.normal[i].dot(rate);
    if (nr < 0.0) lower = std::max(lower, a.offset[i] / nr);
  }
  if (!ra.entered) {
    ++rate_infeasible_;  // no scale of this step fits: leave it (the controller limits)
    return q;
  }
  const double s_rate = std::clamp(1.0, lower, ra.scale);
  if (s_rate != 1.0) {
    q = qm + s_rate * (q - qm);
    ++rate_scalings_;
  }
  return q;
}

// ---- Limits → PTG ----------------------------------------------------------------------

double ndVelocityAlongDirection(const HalfSpaceSet& vs, double dir, double w_max, double v_max, const NdParams& p) {
  double v = v_max;
  const double w = sgn(dir) * w_max;
  for (int j = 0; j <= p.sweep_samples; ++j) {
    const double d = dir * j / p.sweep_samples;
    for (int i = 0; i < vs.size; ++i) {
      const Eigen::Vector3d& n = vs.normal[i];
      v = std::min(v, (vs.offset[i] - n.z() * w) / std::max(1e-6, n.x() * std::cos(d) + n.y() * std::sin(d)));
    }
  }
  // Once aligned the turn stops: (v, 0, 0) too.
  for (int i = 0; i < vs.size; ++i) v = std::min(v, vs.offset[i] / std::max(1e-6, vs.normal[i].x()));
  return std::max(p.speed_floor_mps, p.velocity_margin * v);
}

std::string ndVelocityExpression(const HalfSpaceSet& vs, const NdParams& p) {
  // Same formula as ndVelocityAlongDirection, with dir, V_MAX and W_MAX as symbols.
  std::string terms = "V_MAX";
  for (int j = 0; j <= p.sweep_samples; ++j) {
    const std::string d = "(dir*" + formatNumber(static_cast<double>(j) / p.sweep_samples, 10) + ")";
    for (int i = 0; i < vs.size; ++i) {
      const Eigen::Vector3d& n = vs.normal[i];
      terms += ", (" + formatNumber(vs.offset[i], 10) + " - (" + formatNumber(n.z(), 10) + ")*sgn(dir)*W_MAX)/max(0.000001, (" + formatNumber(n.x(), 10) +
               ")*cos" + d + " + (" + formatNumber(n.y(), 10) + ")*sin" + d + ")";
    }
  }
  for (int i = 0; i < vs.size; ++i)
    terms += ", " + formatNumber(vs.offset[i], 10) + "/max(0.000001, " + formatNumber(vs.normal[i].x(), 10) + ")";
  return "max(" + formatNumber(p.speed_floor_mps, 10) + ", " + formatNumber(p.velocity_margin, 10) + "*min(" + terms + "))";
}

// ---- MRPT robot interface over the callbacks -------------------------------------------

struct NdRobotInterface : public mrpt::nav::CRobot2NavInterface {
  explicit NdRobotInterface(NdNavigator& nav) : nav_(nav) {}

  bool getCurrentPoseAndSpeeds(mrpt::math::TPose2D& pose, mrpt::math::TTwist2D& vel_global,
                               mrpt::system::TTimeStamp& stamp, mrpt::math::TPose2D& odometry,
                               std::string& frame_id) override {
    Pose2 p;
    Twist q;
    double t;
    if (!nav_.robot_.pose_and_twist(p, q, t)) return false;
    pose = mrpt::math::TPose2D(p.x(), p.y(), p.z());
    odometry = pose;
    // MRPT wants the velocity in the world frame; the PTG rotates it back to local.
    const double c = std::cos(p.z()), s = std::sin(p.z());
    vel_global = mrpt::math::TTwist2D(c * q.x() - s * q.y(), s * q.x() + c * q.y(), q.z());
    stamp = mrpt::Clock::fromDouble(t);
    frame_id = "map";
    last_pose_ = p;
    last_twist_ = q;
    return true;
  }

  // MRPT chose to keep the last command (a PTG continuation): the movement assert rules it out.
  bool changeSpeedsNOP() override {
    ++continuations_;
    return true;
  }

  bool changeSpeeds(const mrpt::kinematics::CVehicleVelCmd& cmd) override {
    const auto* holo = dynamic_cast<const mrpt::kinematics::CVehicleVelCmd_Holo*>(&cmd);
    if (!holo) return false;
    HoloCommandFollower::Command c{holo->vel, holo->dir_local, holo->ramp_time, holo->rot_speed};
    nav_.follower_.issue(c, nav_.robot_.now_s(), last_pose_, last_twist_);
    issued_ = true;
    return true;
  }

  double brakingTime() const { return nav_.brakingTime(nav_.limits_.measured_twist); }

  bool stop(bool is_emergency) override {
    // A stop is a blend to zero: as fast as φ_a allows (emergency), or at the usual ramp.
    const double ramp = is_emergency ? brakingTime() : std::max(nav_.t_ramp_max_, brakingTime());
    // MRPT asks again at every step while no way is found: a stop under way that ends no
    // later is kept (restarting it from the measured twist loses half a period each time).
    const double now = nav_.robot_.now_s();
    if (nav_.follower_.stopEndTime() <= now + ramp) return true;
    HoloCommandFollower::Command c{0.0, 0.0, ramp, 0.0};
    nav_.follower_.issue(c, now, last_pose_, last_twist_);
    return true;
  }

  mrpt::kinematics::CVehicleVelCmd::Ptr getEmergencyStopCmd() override { return stopCmd(brakingTime()); }
  mrpt::kinematics::CVehicleVelCmd::Ptr getStopCmd() override {
    return stopCmd(std::max(nav_.t_ramp_max_, brakingTime()));
  }

  bool senseObstacles(mrpt::maps::CSimplePointsMap& obstacles, mrpt::system::TTimeStamp& stamp) override {
    obstacles.clear();
    double t;
    if (!nav_.robot_.obstacles(points_, t)) {
      stale_ = true;
      return false;
    }
    // An old scan says nothing about where obstacles are now: refuse, and MRPT stops.
    stale_ = nav_.robot_.now_s() - t > nav_.params_.obstacle_max_age_s;
    if (stale_) return false;
    for (const Eigen::Vector2d& o : points_) obstacles.insertPoint(static_cast<float>(o.x()), static_cast<float>(o.y()), 0.0f);
    stamp = mrpt::Clock::fromDouble(t);
    return true;
  }

  double getNavigationTime() override { return nav_.robot_.now_s() - time_origin_s_; }
  void resetNavigationTimer() override { time_origin_s_ = nav_.robot_.now_s(); }

  void sendNavigationEndEvent() override { ended_ = true; }
  void sendNavigationEndDueToErrorEvent() override { error_event_ = true; }

  static mrpt::kinematics::CVehicleVelCmd::Ptr stopCmd(double ramp) {
    auto cmd = std::make_shared<mrpt::kinematics::CVehicleVelCmd_Holo>();
    cmd->vel = 0.0;
    cmd->dir_local = 0.0;
    cmd->ramp_time = ramp;
    cmd->rot_speed = 0.0;
    return cmd;
  }

  NdNavigator& nav_;
  Pose2 last_pose_ = Pose2::Zero();
  Twist last_twist_ = Twist::Zero();
  std::vector<Eigen::Vector2d> points_;
  bool stale_ = false;
  bool issued_ = false;  ///< changeSpeeds() was called in this navigation step
  int continuations_ = 0;  ///< changeSpeedsNOP() calls
  bool ended_ = false;
  bool error_event_ = false;
  double time_origin_s_ = 0.0;
};

// MRPT's time loggers, all at once: m_timelogger (the PTG-based steps, enableTimeLog),
// m_navProfiler (enable_time_profiler) and m_timlog_delays, which MRPT keeps on and which
// prints its report when the navigator is destroyed. The last is protected: set from here.
struct ReactiveNavigation : mrpt::nav::CReactiveNavigationSystem {
  using mrpt::nav::CReactiveNavigationSystem::CReactiveNavigationSystem;
  void enableTimeLogs(bool on) {
    enableTimeLog(on);
    m_navProfiler.enable(on);
    m_timlog_delays.enable(on);
  }
};

struct NdNavigator::Impl {
  explicit Impl(NdNavigator& nav) : robot(nav), rnav(robot, false, false) {}
  NdRobotInterface robot;
  ReactiveNavigation rnav;
  std::vector<mrpt::nav::CPTG_Holo_Blend*> ptgs;
};

NdNavigator::NdNavigator(const NdParams& params, const HalfSpaceSet& velocity_space, const NdRobotCallbacks& robot)
    : params_(params), velocity_space_(velocity_space), robot_(robot), guard_(contactGuardParams(params)) {
  impl_ = std::make_unique<Impl>(*this);
  const double omega_reserve = castRay(velocity_space_, Eigen::Vector3d(0, 0, 1)).scale;
  w_max_ = params_.angular_fraction * omega_reserve;
  // V_MAX: the fastest path's speed before the margin, not the cap. CPTG_Holo_Blend measures
  // a path's length past its ramp as (t − T_ramp)·V_MAX, not at the path's own speed
  // expr_V(dir): with V_MAX = 1.5 m/s over paths at 0.8–1 m/s, obstacles past the ramp looked
  // up to 1.8× farther than they are (ND's distances, the secure-distance slow-down, the
  // look-ahead). With V_MAX = max expr_V/margin the overstatement is the reserve's spread
  // over directions. expr_V is unchanged: its min(V_MAX, …) never binds below this.
  v_max_ = params_.speed_floor_mps;
  for (int k = 0; k < params_.num_paths; ++k) {
    const double dir = kPi * (-1.0 + 2.0 * (k + 0.5) / params_.num_paths);
    v_max_ = std::max(v_max_, ndVelocityAlongDirection(velocity_space_, dir, w_max_, params_.speed_cap_mps, params_) /
                                  params_.velocity_margin);
  }
  v_max_ = std::min(v_max_, params_.speed_cap_mps);
  t_ramp_max_ = params_.t_ramp_cap_s;
  path_ramp_s_.assign(params_.num_paths, t_ramp_max_);
  ramp_expression_ = rampLookupExpression(0, params_.num_paths - 1, params_.num_paths);
  shape_radius_ = params_.robot_radius_m + params_.safety_margin_m;

  mrpt::config::CConfigFileMemory cfg;
  cfg.write("CAbstractNavigator", "dist_to_target_for_sending_event", 0.0);
  cfg.write("CAbstractNavigator", "alarm_seems_not_approaching_target_timeout", 30.0);
  // Waypoints: skip to any later one the PTGs see a free path to (confirmed at two steps
  // running), never past the goal; look-ahead targets off: ND heads for the LAST target it
  // is given, which around a corner is behind the wall.
  const std::string wn = "CWaypointsNavigator";
  cfg.write(wn, "max_distance_to_allow_skip_waypoint", params_.ref_distance_m);
  cfg.write(wn, "min_timesteps_confirm_skip_waypoints", 1);
  cfg.write(wn, "waypoint_angle_tolerance", 5.0);
  cfg.write(wn, "multitarget_look_ahead", params_.waypoint_look_ahead);
  const std::string ab = "CAbstractPTGBasedReactive";
  cfg.write(ab, "robotMax_V_mps", params_.speed_cap_mps);
  cfg.write(ab, "robotMax_W_degps", w_max_ * 180.0 / kPi * 1.01);
  cfg.write(ab, "holonomic_method", std::string("CHolonomicND"));
  cfg.write(ab, "motion_decider_method", std::string("CMultiObjMotionOpt_Scalarization"));
  cfg.write(ab, "ref_distance", params_.ref_distance_m);
  cfg.write(ab, "speedfilter_tau", 0.0);
  cfg.write(ab, "secure_distance_start", params_.secure_distance_start);
  cfg.write(ab, "secure_distance_end", params_.secure_distance_end);
  cfg.write(ab, "use_delays_model", false);
  cfg.write(ab, "max_distance_predicted_actual_path", 0.15);
  cfg.write(ab, "enable_obstacle_filtering", false);
  cfg.write(ab, "evaluate_clearance", false);
  const std::string nd = "CHolonomicND";
  cfg.write(nd, "WIDE_GAP_SIZE_PERCENT", 0.25);
  cfg.write(nd, "MAX_SECTOR_DIST_FOR_D2_PERCENT", 0.25);
  cfg.write(nd, "RISK_EVALUATION_SECTORS_PERCENT", 0.10);
  cfg.write(nd, "RISK_EVALUATION_DISTANCE", 0.40);
  cfg.write(nd, "TOO_CLOSE_OBSTACLE", 0.10);
  cfg.write(nd, "TARGET_SLOW_APPROACHING_DISTANCE", 0.40);
  cfg.write(nd, "factorWeights", std::string("1.0 0.5 2.0 0.4"));
  const std::string mo = "CMultiObjectiveMotionOptimizerBase";
  cfg.write(mo, "score1_name", std::string("collision_free_distance_score"));
  cfg.write(mo, "score1_formula", std::string("collision_free_distance"));
  cfg.write(mo, "score2_name", std::string("euclidean_nearness"));
  cfg.write(mo, "score2_formula", std::string("1/(1+dist_eucl_min^2)"));
  cfg.write(mo, "score3_name", std::string("ptg_priority_score"));
  cfg.write(mo, "score3_formula", std::string("ptg_priority"));
  // No "keep the last command" (NOP) continuations: every step issues a command computed
  // with that step's limits. (MRPT 2.5 has no min_normalized_free_space_for_ptg_continuation
  // any more; an assert on the candidate's is_PTG_cont drops the continuation candidate.)
  cfg.write(mo, "movement_assert1", std::string("is_PTG_cont == 0"));
  cfg.write("CMultiObjMotionOpt_Scalarization", "scalar_score_formula",
            std::string("ptg_priority_score*(0.5*collision_free_distance_score + euclidean_nearness)"));
  const std::string rn = "CReactiveNavigationSystem";
  cfg.write(rn, "min_obstacles_height", -1.0);
  cfg.write(rn, "max_obstacles_height", 10.0);
  cfg.write(rn, "PTG_COUNT", 1);
  cfg.write(rn, "PTG0_Type", std::string("CPTG_Holo_Blend"));
  cfg.write(rn, "PTG0_num_paths", params_.num_paths);
  cfg.write(rn, "PTG0_refDistance", params_.ref_distance_m);
  cfg.write(rn, "PTG0_T_ramp_max", t_ramp_max_);
  cfg.write(rn, "PTG0_v_max_mps", v_max_);
  cfg.write(rn, "PTG0_w_max_dps", w_max_ * 180.0 / kPi);
  cfg.write(rn, "PTG0_turningRadiusReference", params_.robot_radius_m);
  cfg.write(rn, "PTG0_expr_V", ndVelocityExpression(velocity_space_, params_));
  cfg.write(rn, "PTG0_expr_W", std::string("W_MAX"));
  cfg.write(rn, "PTG0_expr_T_ramp", std::string("T_ramp_max"));
  cfg.write(rn, "PTG0_robot_radius", params_.robot_radius_m + params_.safety_margin_m);
  cfg.write(rn, "RobotModel_circular_shape_radius", params_.robot_radius_m + params_.safety_margin_m);
  cfg.write(rn, "PTG0_score_priority", 1.0);

  impl_->rnav.setMinLoggingLevel(mrpt::system::LVL_ERROR);
  impl_->robot.setMinLoggingLevel(mrpt::system::LVL_ERROR);
  impl_->rnav.loadConfigFile(cfg);  // reads enable_time_profiler: the time logs are set after it
  impl_->rnav.enableTimeLogs(params_.mrpt_time_log);
  impl_->rnav.initialize();
  for (size_t i = 0; i < impl_->rnav.getPTG_count(); ++i)
    if (auto* p = dynamic_cast<mrpt::nav::CPTG_Holo_Blend*>(impl_->rnav.getPTG(i))) impl_->ptgs.push_back(p);
  if (params_.direction_ramps)
    for (auto* p : impl_->ptgs) useRampLookup(*p, ramp_expression_, path_ramp_s_);
}

NdNavigator::~NdNavigator() = default;

int NdNavigator::continuations() const { return impl_->robot.continuations_; }

// MRPT's navigator reads mrpt::Clock::now() (its "not approaching the target" alarm, the
// iteration's timestamp matched against the pose stamps given to it, the PTG-continuation
// age): on the wall clock those mix two clocks whenever the robot's clock is not the wall's
// (a simulation running slower or faster than real time, sim time, bag replay). Every call
// into MRPT runs on the robot's clock instead, as MRPT's own navigator tests do.
void NdNavigator::useRobotClock() {
  mrpt::Clock::setSimulatedTime(mrpt::Clock::fromDouble(robot_.now_s()));
  mrpt::Clock::setActiveClock(mrpt::Clock::Simulated);
}

void NdNavigator::setLimits(const PlannerLimits& limits) {
  limits_ = limits;
  have_limits_ = true;
  guard_.setLimits(limits);
}

void NdNavigator::navigate(const Pose2& goal) {
  goal_ = goal;
  have_goal_ = true;
  path_.clear();
  following_path_ = false;
  recovering_ = false;
  if (impl_->rnav.getCurrentState() == mrpt::nav::CAbstractNavigator::NAV_ERROR) impl_->rnav.resetNavError();
  mrpt::nav::CAbstractNavigator::TNavigationParams np;
  np.target.target_coords = mrpt::math::TPose2D(goal.x(), goal.y(), goal.z());
  np.target.targetAllowedDistance = static_cast<float>(params_.goal_tolerance_m);
  np.target.targetIsRelative = false;
  np.target.targetDesiredRelSpeed = 0.0;  // ND slows down approaching the target
  impl_->robot.ended_ = false;
  useRobotClock();
  impl_->rnav.navigate(&np);
  state_ = State::kNavigating;
}

void NdNavigator::navigateWaypoints(const std::vector<Eigen::Vector2d>& waypoints_odom, const Pose2& final_goal_odom) {
  const bool new_goal = !have_goal_ || (final_goal_odom.head<2>() - goal_.head<2>()).norm() > 1e-6;
  goal_ = final_goal_odom;
  have_goal_ = true;
  path_ = waypoints_odom;
  following_path_ = true;
  Pose2 pose;
  Twist twist;
  double stamp;
  const bool have_pose = robot_.pose_and_twist(pose, twist, stamp);
  // A replan keeps the stuck clock running (a path replanned in place is no progress).
  if (new_goal) {
    recoveries_ = 0;
    progress_time_s_ = robot_.now_s();
  }
  progress_best_m_ = have_pose ? pathPosition(pose.head<2>()) : 0.0;
  if (recovering_) {
    recovery_end_m_ = progress_best_m_ + params_.recovery_distance_m;  // the recovery goes on along the new path
    state_ = State::kNavigating;
    return;
  }
  startWaypoints();
}

double NdNavigator::pathPosition(const Eigen::Vector2d& robot) const {
  double best = std::numeric_limits<double>::infinity(), at = 0.0, s = 0.0;
  for (std::size_t i = 0; i < path_.size(); ++i) {
    const Eigen::Vector2d a = path_[i];
    const Eigen::Vector2d b = i + 1 < path_.size() ? path_[i + 1] : Eigen::Vector2d(goal_.head<2>());
    const Eigen::Vector2d ab = b - a;
    const double len = ab.norm();
    const double u = len > 1e-9 ? std::clamp((robot - a).dot(ab) / (len * len), 0.0, 1.0) : 0.0;
    const double d = (a + u * ab - robot).norm();
    if (d < best - 1e-9) {
      best = d;
      at = s + u * len;
    }
    s += len;
  }
  return at;
}

Eigen::Vector2d NdNavigator::pathPoint(double s_m) const {
  double s = 0.0;
  for (std::size_t i = 0; i < path_.size(); ++i) {
    const Eigen::Vector2d a = path_[i];
    const Eigen::Vector2d b = i + 1 < path_.size() ? path_[i + 1] : Eigen::Vector2d(goal_.head<2>());
    const double len = (b - a).norm();
    if (s + len >= s_m && len > 1e-9) return a + std::max(0.0, s_m - s) / len * (b - a);
    s += len;
  }
  return goal_.head<2>();
}

bool NdNavigator::superviseProgress(double now_s) {
  if (!following_path_ || path_.empty() || state_ != State::kNavigating) return false;
  Pose2 pose;
  Twist twist;
  double stamp;
  if (!robot_.pose_and_twist(pose, twist, stamp)) return recovering_;
  const double s = pathPosition(pose.head<2>());
  if (s > progress_best_m_ + params_.stuck_progress_m) {
    progress_best_m_ = s;
    progress_time_s_ = now_s;
  }
  const bool near_goal = (goal_.head<2>() - pose.head<2>()).norm() < params_.recovery_lookahead_m;
  if (near_goal) progress_time_s_ = now_s;  // the last metres are MRPT's (its own alarm)
  if (recovering_ && (s >= recovery_end_m_ || near_goal)) {
    // Past the place MRPT could not leave: MRPT again, from here.
    recovering_ = false;
    progress_time_s_ = now_s;
    startWaypoints();
    return false;
  }
  if (now_s - progress_time_s_ > params_.stuck_time_s) {
    std::ostringstream why;
    why << "no progress along the path for " << params_.stuck_time_s << " s";
    beginRecovery(now_s, why.str());
  }
  return recovering_;
}

void NdNavigator::beginRecovery(double now_s, const std::string& why) {
  if (recoveries_ >= params_.max_recoveries) {
    std::ostringstream out;
    out << why << " after " << recoveries_ << " recoveries along the path";
    recovering_ = false;
    state_ = State::kError;
    last_error_ = out.str();
    impl_->robot.stop(true);
    return;
  }
  ++recoveries_;
  ++recoveries_total_;
  recovering_ = true;
  recovery_reason_ = why;
  progress_time_s_ = now_s;
  Pose2 pose;
  Twist twist;
  double stamp;
  const double s = robot_.pose_and_twist(pose, twist, stamp) ? pathPosition(pose.head<2>()) : progress_best_m_;
  progress_best_m_ = s;
  recovery_end_m_ = s + params_.recovery_distance_m;
  if (impl_->rnav.getCurrentState() == mrpt::nav::CAbstractNavigator::NAV_ERROR) impl_->rnav.resetNavError();
  useRobotClock();
  impl_->rnav.cancel();
  state_ = State::kNavigating;
}

Twist NdNavigator::recoveryTwist(const Pose2& pose) const {
  // Towards a carrot on the path, at a speed φ_v allows twice over along that body
  // direction, slowing to stop at the goal; the heading is kept.
  const Eigen::Vector2d carrot = pathPoint(pathPosition(pose.head<2>()) + params_.recovery_lookahead_m);
  const Eigen::Vector2d d = carrot - pose.head<2>();
  const double dist = d.norm();
  if (dist < 1e-6) return Twist::Zero();
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  const Eigen::Vector2d body(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
  const Eigen::Vector2d dir = body / dist;
  const RayResult r = castRay(velocity_space_, Eigen::Vector3d(dir.x(), dir.y(), 0.0));
  const double to_goal = (goal_.head<2>() - pose.head<2>()).norm();
  const double speed = std::min({params_.recovery_speed_mps, 0.5 * r.scale, to_goal});
  return Twist(speed * dir.x(), speed * dir.y(), 0.0);
}

std::size_t NdNavigator::firstWaypointAhead(const Eigen::Vector2d& robot) const {
  // The path's segments, the last one ending at the goal; the nearest to the robot ends at
  // the first waypoint still ahead (the path up to the robot's projection is behind it).
  std::size_t first = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < path_.size(); ++i) {
    const Eigen::Vector2d a = path_[i];
    const Eigen::Vector2d b = i + 1 < path_.size() ? path_[i + 1] : Eigen::Vector2d(goal_.head<2>());
    const Eigen::Vector2d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double u = len2 > 1e-12 ? std::clamp((robot - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d = (a + u * ab - robot).norm();
    if (d < best - 1e-9) {
      best = d;
      first = i + 1;
    }
  }
  return first;
}

void NdNavigator::startWaypoints() {
  Pose2 pose;
  Twist twist;
  double stamp;
  std::size_t first = 0;
  if (robot_.pose_and_twist(pose, twist, stamp)) {
    first = firstWaypointAhead(pose.head<2>());
    // Nor one the robot is at (a target at the robot is no direction).
    while (first < path_.size() && (path_[first] - pose.head<2>()).norm() < params_.waypoint_reached_m) ++first;
  }
  mrpt::nav::TWaypointSequence seq;
  for (std::size_t i = first; i < path_.size(); ++i) {
    // A path point at the goal is the goal, which comes last.
    if ((path_[i] - goal_.head<2>()).norm() <= params_.goal_tolerance_m) continue;
    seq.waypoints.emplace_back(path_[i].x(), path_[i].y(), params_.waypoint_reached_m, true);
  }
  // The goal: never skipped (MRPT may head for it once it is reachable), approached slowly.
  seq.waypoints.emplace_back(goal_.x(), goal_.y(), params_.goal_tolerance_m, false, std::nullopt, 0.0);
  path_sent_ = seq.waypoints.size();
  if (impl_->rnav.getCurrentState() == mrpt::nav::CAbstractNavigator::NAV_ERROR) impl_->rnav.resetNavError();
  impl_->robot.ended_ = false;
  // A new sequence replaces the old one without a stop: MRPT keeps navigating and the
  // follower keeps the last command until the next step chooses one for the new path.
  useRobotClock();
  impl_->rnav.navigateWaypoints(seq);
  state_ = State::kNavigating;
}

int NdNavigator::waypointIndex() const {
  if (!following_path_) return -1;
  const mrpt::nav::TWaypointStatusSequence st = impl_->rnav.getWaypointNavStatus();
  return st.waypoint_index_current_goal;
}

int NdNavigator::waypointCount() const { return following_path_ ? static_cast<int>(path_sent_) : 0; }

void NdNavigator::cancel() {
  impl_->rnav.cancel();
  recovering_ = false;
  have_goal_ = false;
  following_path_ = false;
  path_.clear();
  state_ = State::kIdle;
}

double NdNavigator::rampTimeTo(const Twist& target) const {
  // The shortest T with (target − q_m)/T inside every row of φ_a(q_m), within [min, cap].
  const HalfSpaceSet& a = limits_.acceleration_space;
  const Twist delta = target - limits_.measured_twist;
  double t_need = params_.t_ramp_min_s;
  for (int i = 0; i < a.size; ++i) {
    const double need = a.normal[i].dot(delta);
    if (need <= 0.0) continue;
    // b ≤ 0: the zero rate is outside (cornering too fast) — the longest ramp.
    t_need = std::max(t_need, a.offset[i] > 1e-9 ? need / a.offset[i] : params_.t_ramp_cap_s);
  }
  return std::min(t_need, params_.t_ramp_cap_s);
}

void NdNavigator::step() {
  // Live limits → PTG (before the step, which calls onNewNavDynamicState).
  if (have_limits_) {
    t_ramp_max_ = params_.t_ramp_min_s;
    for (int k = 0; k < params_.num_paths; ++k) {
      const double dir = kPi * (-1.0 + 2.0 * (k + 0.5) / params_.num_paths);
      const double v = ndVelocityAlongDirection(velocity_space_, dir, w_max_, v_max_, params_);
      path_ramp_s_[k] = rampTimeTo(Twist(v * std::cos(dir), v * std::sin(dir), sgn(dir) * w_max_));
      t_ramp_max_ = std::max(t_ramp_max_, path_ramp_s_[k]);
    }
    // Off: MRPT's own expr_T_ramp ("T_ramp_max") stays; the table says what it uses.
    if (!params_.direction_ramps) std::fill(path_ramp_s_.begin(), path_ramp_s_.end(), t_ramp_max_);
  }
  if (params_.direction_ramps)
    for (auto* p : impl_->ptgs) useRampLookup(*p, ramp_expression_, path_ramp_s_);
  const double shape = fittedShapeRadius();
  const bool reshape = std::abs(shape - shape_radius_) > 1e-4;
  shape_radius_ = shape;
  for (auto* p : impl_->ptgs) {
    if (reshape) p->setRobotShapeRadius(shape_radius_);
    HoloBlendAccess::vMax(*p) = v_max_;
    HoloBlendAccess::wMax(*p) = w_max_;
    HoloBlendAccess::tRampMax(*p) = t_ramp_max_;
  }

  const double now = robot_.now_s();
  if (superviseProgress(now)) return;  // the recovery drives: MRPT waits
  if (state_ == State::kError) return;
  const auto before = impl_->rnav.getCurrentState();
  impl_->robot.issued_ = false;
  // Until the next step: the measured interval between steps (2 periods before there is one).
  const double hold_s = last_step_s_ > -1e8 && now - last_step_s_ < 1.0 ? now - last_step_s_ : 2.0 * params_.control_period_s;
  last_step_s_ = now;
  const HoloCommandFollower before_step = follower_;
  useRobotClock();
  impl_->rnav.navigationStep();
  if (impl_->robot.issued_) {
    recordDecision();
    decision_.guard_stopped = !brakingPathClear(hold_s);
    if (decision_.guard_stopped) {
      ++guard_stops_;
      // A stop under way goes on (stop() keeps it unless a fresh one ends sooner).
      if (before_step.isStop()) follower_ = before_step;
      impl_->robot.stop(true);
    }
  }
  const auto after = impl_->rnav.getCurrentState();
  if (impl_->robot.stale_) {
    state_ = State::kStaleObstacles;
    if (after == mrpt::nav::CAbstractNavigator::NAV_ERROR) impl_->rnav.resetNavError();
    // Stop now; navigation resumes with the next fresh scan.
    impl_->robot.stop(true);
    return;
  }
  if (state_ == State::kStaleObstacles && have_goal_) {
    if (following_path_) startWaypoints();
    else navigate(goal_);
    return;
  }
  if (after == mrpt::nav::CAbstractNavigator::NAV_ERROR) {
    last_error_ = impl_->rnav.getErrorReason().error_msg;
    if (following_path_ && state_ == State::kNavigating) {
      beginRecovery(now, "MRPT: " + last_error_);  // kError once the recoveries are used up
      return;
    }
    state_ = State::kError;
    impl_->robot.stop(true);
    return;
  }
  if (have_goal_ && before == mrpt::nav::CAbstractNavigator::NAVIGATING && after == mrpt::nav::CAbstractNavigator::IDLE) {
    // With waypoints only the final goal ends the navigation.
    if (!following_path_ || impl_->rnav.getWaypointNavStatus().final_goal_reached) state_ = State::kReached;
  }
}

double NdNavigator::fittedShapeRadius() {
  // A fixed shape of footprint + margin sees every passage narrower than twice that as
  // closed — though the global path leads through it (it keeps only footprint + ≤ 0.03 m):
  // ND then circles at the passage's waypoint until MRPT's not-approaching alarm. The
  // shape is the full margin where the way is wide, and shrinks to the narrowest clearance
  // of the path within the PTG's range (less a slack), never below the least margin.
  const double full = params_.robot_radius_m + params_.safety_margin_m;
  const double least = params_.robot_radius_m + params_.min_safety_margin_m;
  if (!following_path_ || path_.empty() || full <= least) return full;
  Pose2 pose;
  Twist twist;
  double stamp;
  if (!robot_.pose_and_twist(pose, twist, stamp) || !robot_.obstacles(shape_points_, stamp)) return full;
  const double c = std::cos(pose.z()), s = std::sin(pose.z());
  for (Eigen::Vector2d& o : shape_points_) o = pose.head<2>() + Eigen::Vector2d(c * o.x() - s * o.y(), s * o.x() + c * o.y());
  // The path ahead from the robot's nearest segment, sampled every 5 cm up to ref_distance_m.
  const Eigen::Vector2d robot = pose.head<2>();
  const std::size_t first = firstWaypointAhead(robot);
  auto vertex = [&](std::size_t i) { return i < path_.size() ? path_[i] : Eigen::Vector2d(goal_.head<2>()); };
  Eigen::Vector2d a = robot;
  if (first >= 1 && first <= path_.size()) {
    const Eigen::Vector2d p0 = vertex(first - 1), p1 = vertex(first), d = p1 - p0;
    const double len2 = d.squaredNorm();
    a = len2 > 1e-12 ? Eigen::Vector2d(p0 + std::clamp((robot - p0).dot(d) / len2, 0.0, 1.0) * d) : p0;
  }
  double clearance2 = std::numeric_limits<double>::infinity();
  auto sample = [&](const Eigen::Vector2d& q) {
    for (const Eigen::Vector2d& o : shape_points_) clearance2 = std::min(clearance2, (o - q).squaredNorm());
  };
  double travelled = 0.0;
  const double step = 0.05;
  for (std::size_t i = first; i <= path_.size() && travelled < params_.ref_distance_m; ++i) {
    const Eigen::Vector2d b = vertex(i);
    const double len = (b - a).norm();
    for (double u = 0.0; u < len && travelled + u < params_.ref_distance_m; u += step) sample(a + (u / len) * (b - a));
    travelled += len;
    a = b;
  }
  if (travelled < params_.ref_distance_m) sample(a);
  if (!std::isfinite(clearance2)) return full;
  return std::clamp(std::sqrt(clearance2) - params_.passage_slack_m, least, full);
}

double NdNavigator::brakingTime(const Twist& q) const {
  // Shortest blend to zero inside φ_a: the twist scaled down along −q at the largest rate
  // the acceleration space allows (proportional braking keeps the path).
  if (!have_limits_ || q.norm() < 1e-6) return params_.t_ramp_min_s;
  const RayResult r = castRay(limits_.acceleration_space, -q);
  const double t = r.entered && r.scale > 0.0 ? 1.0 / r.scale : params_.t_ramp_cap_s;
  return std::clamp(t, params_.t_ramp_min_s, params_.t_ramp_cap_s);
}

bool NdNavigator::brakingPathClear(double hold_s) {
  // The command just issued, followed until the next step, then a stop at the braking
  // rate from there: the footprint (plus stop_clearance_m) must stay off every scan point.
  // MRPT checks its paths' geometry only, as if the robot could stop at once; this keeps
  // a way to stop without contact at every step (the next step may find no way).
  const Pose2 pose0 = impl_->robot.last_pose_;
  const double c0 = std::cos(pose0.z()), s0 = std::sin(pose0.z());
  obstacles_odom_.clear();
  for (const Eigen::Vector2d& o : impl_->robot.points_)
    obstacles_odom_.emplace_back(pose0.x() + c0 * o.x() - s0 * o.y(), pose0.y() + s0 * o.x() + c0 * o.y());
  // A point already closer than that may not come closer (so the robot can leave it).
  const double r = params_.robot_radius_m + params_.stop_clearance_m;
  allowed_sq_.resize(obstacles_odom_.size());
  for (std::size_t i = 0; i < obstacles_odom_.size(); ++i)
    allowed_sq_[i] = std::min(r * r, (obstacles_odom_[i] - pose0.head<2>()).squaredNorm() - 1e-9);
  auto clear = [&](const Pose2& p) {
    for (std::size_t i = 0; i < obstacles_odom_.size(); ++i)
      if ((obstacles_odom_[i] - p.head<2>()).squaredNorm() < allowed_sq_[i]) return false;
    return true;
  };
  const double dt = params_.control_period_s;
  HoloCommandFollower sim = follower_;
  Pose2 pose = pose0;
  Twist q = impl_->robot.last_twist_;
  double t = robot_.now_s();
  const int hold = std::max(1, static_cast<int>(std::lround(hold_s / dt)));
  for (int i = 0; i < hold; ++i, t += dt) {
    q = sim.twist(t, pose, velocity_space_, nullptr, dt);
    pose = integrateTwist(pose, q, dt);
    if (!clear(pose)) return false;
  }
  const double tb = brakingTime(q);
  sim.issue(HoloCommandFollower::Command{0.0, 0.0, tb, 0.0}, t, pose, q);
  for (const double t_end = t + tb + dt; t < t_end; t += dt) {
    q = sim.twist(t, pose, velocity_space_, nullptr, dt);
    pose = integrateTwist(pose, q, dt);
    if (!clear(pose)) return false;
  }
  return true;
}

void NdNavigator::recordDecision() {
  NdDecision& d = decision_;
  d.valid = true;
  d.time_s = robot_.now_s();
  d.pose = impl_->robot.last_pose_;
  d.twist = impl_->robot.last_twist_;
  d.command = follower_.command();
  d.predicted_path.clear();
  d.path_index = -1;
  if (impl_->ptgs.empty()) return;
  mrpt::nav::CPTG_Holo_Blend& ptg = *impl_->ptgs.front();
  const uint16_t k = ptg.alpha2index(d.command.dir_local_rad);
  d.path_index = k;
  // Directions are quantised: the PTG's path k is what MRPT evaluated.
  const auto cmd = ptg.directionToMotionCommand(k);
  const auto* holo = dynamic_cast<const mrpt::kinematics::CVehicleVelCmd_Holo*>(cmd.get());
  d.ptg_speed_mps = holo ? holo->vel : 0.0;
  d.t_ramp_s = holo ? holo->ramp_time : 0.0;
  const size_t n = ptg.getPathStepCount(k);
  const double c = std::cos(d.pose.z()), s = std::sin(d.pose.z());
  const size_t stride = std::max<size_t>(1, static_cast<size_t>(std::lround(0.05 / ptg.getPathStepDuration())));
  for (size_t i = 0; i <= n; i += stride) {
    const mrpt::math::TPose2D p = ptg.getPathPose(k, static_cast<uint32_t>(i));
    d.predicted_path.emplace_back(d.pose.x() + c * p.x - s * p.y, d.pose.y() + s * p.x + c * p.y, d.pose.z() + p.phi);
  }
}

Twist NdNavigator::command() {
  Pose2 p;
  Twist q;
  double pose_stamp_s, points_stamp_s;
  if (!robot_.pose_and_twist(p, q, pose_stamp_s)) return Twist::Zero();
  Twist cmd = recovering_ ? recoveryTwist(p)
                          : follower_.twist(robot_.now_s(), p, velocity_space_, nullptr, params_.control_period_s);
  // The contact guard before the rate limit: a cut it asks for beyond φ_a's braking is
  // spread over the next periods, never a rate the wheels cannot grip at.
  if (params_.contact_guard && robot_.obstacles(guard_points_, points_stamp_s)) guard_.limit(guard_points_, cmd);
  return have_limits_ ? follower_.limitStep(cmd, limits_, params_.control_period_s) : cmd;
}

std::string NdNavigator::status() const {
  std::ostringstream out;
  switch (state_) {
    case State::kIdle: out << "idle"; break;
    case State::kNavigating:
      out << "navigating";
      if (recovering_)
        out << " (recovery " << recoveries_ << "/" << params_.max_recoveries << " along the path: " << recovery_reason_ << ")";
      else if (following_path_)
        out << " waypoint " << waypointIndex() + 1 << "/" << waypointCount();
      break;
    case State::kReached: out << "reached"; break;
    case State::kStaleObstacles: out << "stopped: obstacle data older than " << params_.obstacle_max_age_s << " s"; break;
    case State::kError: out << "error: " << last_error_; break;
  }
  out << " V_MAX=" << v_max_ << " W_MAX=" << w_max_ << " T_ramp_max=" << t_ramp_max_ << " R=" << shape_radius_;
  return out.str();
}

// ---- Episode adapter -------------------------------------------------------------------

NdPlannerStep::NdPlannerStep(const RobotModel& model, const NdParams& params, double nav_period_s)
    : params_(params), nav_period_s_(nav_period_s) {
  buildVelocitySpace(model, velocity_space_);
  NdRobotCallbacks cb;
  cb.now_s = [this] { return now_s_; };
  cb.pose_and_twist = [this](Pose2& p, Twist& q, double& t) {
    p = pose_;
    q = twist_;
    t = now_s_;
    return true;
  };
  cb.obstacles = [this](std::vector<Eigen::Vector2d>& pts, double& t) {
    pts = points_;
    t = points_stamp_s_;
    return points_stamp_s_ > -1e8;
  };
  nav_ = std::make_unique<NdNavigator>(params_, velocity_space_, cb);
}

void NdPlannerStep::setPathProvider(PathProvider provider, double replan_period_s) {
  path_provider_ = std::move(provider);
  replan_period_s_ = replan_period_s;
}

void NdPlannerStep::plan(const Pose2& goal) {
  last_plan_s_ = now_s_;
  path_.clear();
  if (path_provider_ && path_provider_(pose_, goal, path_) && !path_.empty()) {
    nav_->navigateWaypoints(path_, goal);
    ++paths_fed_;
  } else if (!nav_->followingPath() || nav_->state() != NdNavigator::State::kNavigating) {
    nav_->navigate(goal);  // no path (yet): the goal alone; a path being followed is kept
  }
}

PlannerStep NdPlannerStep::step() {
  return [this](const PlannerStepInput& in, PlannerStepOutput& out) {
    now_s_ = in.time_s;
    pose_ = in.pose;
    twist_ = in.twist;
    points_ = *in.obstacles_base;
    points_stamp_s_ = in.obstacles_stamp_s;
    nav_->setLimits(*in.limits);
    if (in.path && !in.path->empty()) {
      // The navigation session's global path (odom): followed as MRPT waypoints, replaced on
      // a replan without stopping.
      if (in.new_goal || in.path_changed) {
        nav_->navigateWaypoints(*in.path, in.target);
        ++paths_fed_;
      }
      if (in.new_goal) last_nav_s_ = -1e9;
    } else if (in.new_goal) {
      plan(in.target);
      last_nav_s_ = -1e9;
    } else if (path_provider_ && replan_period_s_ > 0.0 && nav_->state() == NdNavigator::State::kNavigating &&
               in.time_s - last_plan_s_ >= replan_period_s_ - 1e-9) {
      plan(in.target);
    }
    if (in.time_s - last_nav_s_ >= nav_period_s_ - 1e-9) {
      nav_->step();
      last_nav_s_ = in.time_s;
    }
    out.goal_reached = nav_->state() == NdNavigator::State::kReached;
    out.command = out.goal_reached ? Twist::Zero() : nav_->command();
  };
}

}  // namespace planners
}  // namespace kiwi_controller

#include "kiwi_controller/master/drive_controller.hpp"
#include "kiwi_controller/loop/loop_timing.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace kiwi_controller {
namespace master {

const char* toString(DriveMode mode) {
  switch (mode) {
    case DriveMode::kStarting: return "starting";
    case DriveMode::kWaitingForCommand: return "waiting for a fresh command";
    case DriveMode::kDriving: return "driving";
    case DriveMode::kTimeoutStop: return "cmd_vel timeout stop";
    case DriveMode::kFaultStop: return "fault stop";
    case DriveMode::kSupportStop: return "CoG outside the support polygon: stop";
  }
  return "?";
}

namespace {

// A fault stop's powered rims count as at rest below this (the rest tests' 1 mm/s).
constexpr double kPoweredRimAtRest_mps = 1e-3;
}  // namespace

// The messages name the fields, which are also the node's parameter names.
std::string validate(const DriveControllerConfig& c) {
  if (!std::isfinite(c.control_rate_hz) || c.control_rate_hz < 1.0 || c.control_rate_hz > 2000.0)
    return "control_rate_hz: must be within 1..2000 Hz" + gotValue(c.control_rate_hz);
  if (!std::isfinite(c.cmd_vel_timeout_s) || c.cmd_vel_timeout_s <= 0.0)
    return "cmd_vel_timeout_s: must be > 0 s" + gotValue(c.cmd_vel_timeout_s);
  if (c.cmd_vel_timeout_s < 2.0 / c.control_rate_hz) {
    char periods[96];
    std::snprintf(periods, sizeof periods, "must be at least two control periods (%g s at control_rate_hz %g)",
                  2.0 / c.control_rate_hz, c.control_rate_hz);
    return "cmd_vel_timeout_s: " + std::string(periods) + gotValue(c.cmd_vel_timeout_s);
  }
  if (!std::isfinite(c.tracking_tolerance_mps) || c.tracking_tolerance_mps < 0.0)
    return "tracking_tolerance_mps: must be >= 0 m/s" + gotValue(c.tracking_tolerance_mps);
  if (!std::isfinite(c.absurd_command_factor) || c.absurd_command_factor < 1.0)
    return "absurd_command_factor: must be >= 1" + gotValue(c.absurd_command_factor);
  if (!(c.force_limit_friction_fraction > 0.0 && c.force_limit_friction_fraction <= 1.0))
    return "force_limit_friction_fraction: must be within (0, 1], a fraction of the robot's mu" +
           gotValue(c.force_limit_friction_fraction);
  return {};
}

void CommandSlot::write(const Twist& twist, double receipt_time_s) {
  const std::uint64_t v = version_.load(std::memory_order_relaxed);
  version_.store(v + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  vx_.store(twist.x(), std::memory_order_relaxed);
  vy_.store(twist.y(), std::memory_order_relaxed);
  wz_.store(twist.z(), std::memory_order_relaxed);
  time_.store(receipt_time_s, std::memory_order_relaxed);
  sequence_.store(sequence_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  version_.store(v + 2, std::memory_order_release);
}

CommandSlot::Command CommandSlot::read() const {
  Command c;
  for (;;) {
    const std::uint64_t v1 = version_.load(std::memory_order_acquire);
    if (v1 & 1u) continue;  // a write is in progress; it takes nanoseconds
    c.twist = {vx_.load(std::memory_order_relaxed), vy_.load(std::memory_order_relaxed),
               wz_.load(std::memory_order_relaxed)};
    c.receipt_time_s = time_.load(std::memory_order_relaxed);
    c.sequence = sequence_.load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (version_.load(std::memory_order_relaxed) == v1) return c;
  }
}

DriveController::DriveController(const RobotModel& model, const DriveControllerConfig& config, CanMaster& master)
    : model_(&model),
      limit_model_(&model),
      friction_model_(model),
      friction_source_(&model),
      config_(config),
      master_(master),
      period_s_(1.0 / config.control_rate_hz),
      workspace_(model),
      warm_workspace_(model) {
  // The robot's own top speeds, for the absurd-command bound: ray casts through φ_v.
  for (int deg = 0; deg < 360; ++deg) {
    const double a = deg * M_PI / 180.0;
    const RayResult r = castRay(workspace_.velocity_space, Eigen::Vector3d(std::cos(a), std::sin(a), 0.0));
    if (std::isfinite(r.scale) && r.scale > max_linear_speed_mps_) max_linear_speed_mps_ = r.scale;
  }
  for (double sign : {1.0, -1.0}) {
    const RayResult r = castRay(workspace_.velocity_space, Eigen::Vector3d(0.0, 0.0, sign));
    if (std::isfinite(r.scale) && r.scale > max_angular_speed_radps_) max_angular_speed_radps_ = r.scale;
  }
  input_.dt_s = period_s_;
  result_.limiter.wheel_speeds_mps = WheelVector::Zero(model.wheel_count);
}

void DriveController::warmUp() {
  limiterStep(*limit_model_, input_, warm_workspace_, warm_limiter_);
  if (config_.force_limits)
    wheelForceBudget(*limit_model_, input_.measured_twist, warm_limiter_.limited_accel,
                     config_.force_limit_friction_fraction * limit_model_->params.friction_coefficient, warm_budget_);
}

// Rows for the faulted wheels of a fault stop (LimiterInput::extra_rows), in rate coordinates
// at the plan's start twist. The drive force of wheel k is affine in the rate (the CoG
// acceleration is the rate plus turning terms), so its row comes from two evaluations per axis.
int DriveController::markUnpowered() {
  unpowered_.fill(false);
  int count = 0;
  for (int k = 0; k < model_->wheel_count; ++k) {
    const kiwi_co402_state_t state = master_.wheel(k).drive_state;
    if (state == KIWI_CO402_OPERATION_ENABLED) continue;  // follows the plan
    // In Fault reaction active the wheel takes the node's target whenever that is nearer
    // standstill than its own ramp: the stop along the twist's ray (the limiter's scaled
    // rate) is what it follows then. Forcing the plan onto its ramp instead (a row
    // s·J_k·ν̇ ≤ −a_ramp) made the projection trade the robot's deceleration for that
    // wheel's and lengthened encoder-fault stops (0.30 → 0.53 m at (0.4, 0.4, 1.8)).
    if (state == KIWI_CO402_FAULT_REACTION_ACTIVE) continue;
    unpowered_[k] = true;  // Fault, restarting, disabled
    ++count;
  }
  return count;
}

void DriveController::addFaultedWheelRows() {
  faulted_wheel_rows_.clear();
  const Twist& twist = input_.measured_twist;
  Eigen::Vector3d drive0, load0;
  wheelForces(*model_, cogAcceleration(*model_, twist, Twist::Zero()), drive0, load0);
  for (int k = 0; k < model_->wheel_count; ++k) {
    if (!unpowered_[k]) continue;
    // Not powered: no drive force, within 1 % of its static load.
    Eigen::Vector3d gradient;
    for (int axis = 0; axis < 3; ++axis) {
      Eigen::Vector3d drive, load;
      wheelForces(*model_, cogAcceleration(*model_, twist, Twist::Unit(axis)), drive, load);
      gradient(axis) = drive(k) - drive0(k);
    }
    const double tolerance_N = 0.01 * model_->static_load_N(k);
    faulted_wheel_rows_.add(gradient, tolerance_N - drive0(k), ConstraintKind::kNone, k);
    faulted_wheel_rows_.add(-gradient, tolerance_N + drive0(k), ConstraintKind::kNone, k);
  }
}

// With the drive forces F = D·a_cog and a_cog = T·ν̇ + (turning terms), T the rate's part, the
// unpowered wheels' rows leave the rates ν̇ with (D T)_k ν̇ = 0: ν̇ = M⁻¹ J_pᵀ f_p (D T = J⁻ᵀ M).
// Over ν + span(M⁻¹ J_pᵀ) the kinetic energy ½ νᵀ M ν is least where its gradient M ν is
// orthogonal to that span: J_p ν* = 0, the powered rims at rest. Zero twist is in that set only
// when the start twist does not turn an unpowered wheel's rim in the M-metric (then ν* = 0).
// One 3×3 system: J_i ν* = 0 for a powered wheel, (D T)_k (ν* − ν) = 0 for an unpowered one.
Twist DriveController::leastEnergyTwist(const Twist& twist) const {
  Eigen::Matrix3d rate_part = Eigen::Matrix3d::Identity();
  rate_part(0, 2) = -model_->params.cog_m.y();
  rate_part(1, 2) = model_->params.cog_m.x();
  const Eigen::Matrix3d force_per_rate = model_->drive_force_per_cog_accel * rate_part;
  Eigen::Matrix3d a;
  Eigen::Vector3d b;
  for (int k = 0; k < 3; ++k) {
    if (unpowered_[k]) {
      a.row(k) = force_per_rate.row(k);
      b(k) = force_per_rate.row(k).dot(twist);
    } else {
      a.row(k) = model_->inverse_jacobian.row(k);
      b(k) = 0.0;
    }
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(a);
  if (!lu.isInvertible()) return twist;
  const Twist target = lu.solve(b);
  return target.allFinite() ? target : twist;
}

const char* DriveController::rejectCommand(const Twist& twist) const {
  if (!twist.allFinite()) return "not finite (NaN or Inf)";
  if (std::hypot(twist.x(), twist.y()) > config_.absurd_command_factor * max_linear_speed_mps_)
    return "linear speed beyond the absurd-command bound";
  if (std::abs(twist.z()) > config_.absurd_command_factor * max_angular_speed_radps_)
    return "angular speed beyond the absurd-command bound";
  return nullptr;
}

void DriveController::setModel(const RobotModel& model) {
  if (&model != model_) brake_to_holdable_ = true;  // checked against the new model next cycle
  model_ = &model;
}

void DriveController::setFriction(double friction_coefficient, double friction_safety) {
  set_friction_ = friction_coefficient;
  set_safety_ = friction_safety;
}

// The model the limiter uses this cycle: model_ itself while the friction in use is its own
// (today's numbers exactly), else the owned copy with μ and the safety factor replaced.
void DriveController::selectFriction(DriveMode mode) {
  double mu = model_->params.friction_coefficient, safety = model_->params.friction_safety;
  if (estimator_) {
    mu = estimator_->frictionInUse();
    safety = estimator_->settings().friction_safety;
  } else if (set_friction_ > 0.0) {
    mu = set_friction_;
    safety = set_safety_;
  }
  if (mu == model_->params.friction_coefficient && safety == model_->params.friction_safety) {
    limit_model_ = model_;
  } else {
    if (friction_source_ != model_) {
      friction_model_ = *model_;  // same wheel count: the vectors keep their storage
      friction_source_ = model_;
    }
    friction_model_.params.friction_coefficient = mu;
    friction_model_.params.friction_safety = safety;
    limit_model_ = &friction_model_;
  }
  const double usable = limit_model_->params.usableFriction();
  // Less friction while driving: the twist may no longer be holdable (as after setModel).
  if (last_usable_friction_ >= 0.0 && usable < last_usable_friction_ && mode == DriveMode::kDriving)
    brake_to_holdable_ = true;
  last_usable_friction_ = usable;
  result_.friction_in_use = mu;
  result_.friction_safety = safety;
}

void DriveController::setSupportStop(bool stop, double now_s) {
  if (support_stop_ && !stop) support_clear_since_s_ = now_s;
  support_stop_ = stop;
}

void DriveController::cycle(double now_s, const CommandSlot::Command& latest) {
  const double poll_start_s = monotonicNow_s();
  master_.poll(now_s);
  const double compute_start_s = monotonicNow_s();

  DriveMode mode;
  if (master_.anyFault()) {
    fault_latched_ = true;
    mode = DriveMode::kFaultStop;
  } else if (support_stop_) {
    mode = DriveMode::kSupportStop;
  } else if (!master_.allOperational()) {
    mode = fault_latched_ ? DriveMode::kFaultStop : DriveMode::kStarting;
  } else {
    // Only a command received after the bus (re)became operational may drive: no
    // surprise start from a command that was sent before a fault or before start-up.
    // Likewise after a support stop: only a command received after the CoG came back inside.
    const bool fresh = latest.sequence != 0 && latest.receipt_time_s >= master_.operationalSince_s() &&
                       latest.receipt_time_s >= support_clear_since_s_;
    if (fresh) fault_latched_ = false;
    if (!fresh) {
      mode = fault_latched_ ? DriveMode::kFaultStop : DriveMode::kWaitingForCommand;
    } else if (now_s - latest.receipt_time_s > config_.cmd_vel_timeout_s) {
      mode = DriveMode::kTimeoutStop;
    } else {
      mode = DriveMode::kDriving;
    }
  }

  // A stop requests zero twist; the limiter brakes on the boundary of φ_a.
  input_.requested_twist = mode == DriveMode::kDriving ? latest.twist : Twist::Zero();
  const bool fresh = master_.feedbackFresh(now_s);
  bool closed_loop = false;
  if (fresh) {
    // Zeroed to its full capacity, then sized: GCC 12 cannot see that the product reads only
    // wheel_count entries and warns (-Wmaybe-uninitialized) about the others.
    WheelVector rim = WheelVector::Zero(kMaxWheels);
    rim.conservativeResize(model_->wheel_count);
    WheelVector deviation = WheelVector::Zero(model_->wheel_count);
    for (int i = 0; i < model_->wheel_count; ++i) rim[i] = master_.wheel(i).rim_speed_mps;
    result_.feedback_twist = forwardKinematics(*model_, rim);
    inverseKinematics(*model_, result_.feedback_twist - last_limited_twist_, deviation);
    closed_loop = deviation.cwiseAbs().maxCoeff() > config_.tracking_tolerance_mps;
  }
  input_.measured_twist = closed_loop ? result_.feedback_twist : last_limited_twist_;
  const bool aware_stop = mode == DriveMode::kFaultStop && config_.fault_aware_braking;
  const int unpowered = aware_stop ? markUnpowered() : 0;
  if (unpowered > 0 && !fresh) {
    // Open loop (a drive sends no feedback): once the powered rims are at rest, what still
    // moves is the coast on the unpowered wheels, which no drive brakes and no feedback
    // shows. The plan drops it and holds the powered rims at exactly zero (an unpowered
    // wheel follows no reference).
    WheelVector rim = WheelVector::Zero(kMaxWheels);
    rim.conservativeResize(model_->wheel_count);
    inverseKinematics(*model_, input_.measured_twist, rim);
    double powered_rim_mps = 0.0;
    for (int i = 0; i < model_->wheel_count; ++i)
      if (!unpowered_[i]) powered_rim_mps = std::max(powered_rim_mps, std::abs(rim[i]));
    if (powered_rim_mps <= kPoweredRimAtRest_mps) input_.measured_twist = Twist::Zero();
  }
  // The estimator sees this cycle's wheels; its μ in use limits this cycle's step.
  if (estimator_) estimator_->update(now_s, result_.feedback_twist, fresh);
  selectFriction(mode);
  // After a model switch: while the new model cannot hold the twist (0 outside its
  // acceleration space), the request is a stop, so the limiter brakes with the largest safe
  // deceleration of the new space; the command resumes once the twist is holdable.
  result_.braking_to_holdable = false;
  if (brake_to_holdable_) {
    if (mode != DriveMode::kDriving ||
        // (a twist the limiter scaled onto the turning boundary has a reserve of 1 within rounding)
        turningReserve(*limit_model_, input_.measured_twist, limit_model_->params.usableFriction()) >= 1.0 - 1e-9) {
      brake_to_holdable_ = false;
    } else {
      input_.requested_twist = Twist::Zero();
      result_.braking_to_holdable = true;
    }
  }
  input_.extra_rows = nullptr;
  if (unpowered > 0) {
    addFaultedWheelRows();
    // Closed loop the request stays zero: the nearest rate to it that the rows allow brakes
    // the translation first (turning it into spin where it must), and each cycle starts
    // from the measured twist. Open loop that plan is never corrected and creeps towards zero
    // for seconds on its turning terms; the request is the least-energy twist instead: the
    // powered rims come to rest in their braking time, the rest coasts (docs/node.md).
    if (!fresh) input_.requested_twist = leastEnergyTwist(input_.measured_twist);
    input_.extra_rows = &faulted_wheel_rows_;
  }
  limiterStep(*limit_model_, input_, workspace_, result_.limiter);
  last_limited_twist_ = result_.limiter.limited_twist;
  for (int i = 0; i < model_->wheel_count; ++i) refs_mps_[i] = result_.limiter.wheel_speeds_mps[i];
  result_.force_budget_sent = config_.force_limits;
  if (config_.force_limits) {
    wheelForceBudget(*limit_model_, input_.measured_twist, result_.limiter.limited_accel,
                     config_.force_limit_friction_fraction * limit_model_->params.friction_coefficient,
                     result_.force_budget);
    for (int i = 0; i < model_->wheel_count; ++i)
      forces_[i] = {result_.force_budget.planned_force_N[i], result_.force_budget.min_force_N[i],
                    result_.force_budget.max_force_N[i]};
  }
  const double send_start_s = monotonicNow_s();
  master_.sendCycle(now_s, refs_mps_.data(), true, config_.force_limits ? forces_.data() : nullptr);
  const double send_end_s = monotonicNow_s();
  result_.poll_s = compute_start_s - poll_start_s;
  result_.compute_s = send_start_s - compute_start_s;
  result_.send_s = send_end_s - send_start_s;

  result_.time_s = now_s;
  result_.mode = mode;
  result_.bus_state = master_.busState();
  result_.requested_twist = input_.requested_twist;
  result_.command_twist = latest.twist;
  result_.measured_twist = input_.measured_twist;
  result_.measured_from_feedback = closed_loop;
  result_.feedback_fresh = fresh;
  result_.command_sequence = latest.sequence;
  result_.command_age_s = latest.sequence ? now_s - latest.receipt_time_s : -1.0;

  integrateOdometry(now_s);
  odom_last_time_s_ = now_s;
}

void DriveController::integrateOdometry(double now_s) {
  result_.odometry_aided = false;
  const int n = model_->wheel_count;
  // A wheel's feedback stopped (its amplifier lost power, its encoder with it: docs/faults.md,
  // the unpowered wheel) while the IMU works: the IMU's twist carries the pose, and the
  // wheels' positions are taken afresh once every wheel reports again (the gap's increments
  // are the IMU's; a rebooted amplifier counts anew).
  const bool imu_ok = estimator_ && estimator_->status().imu == estimation::ImuState::kOk;
  if ((wheel_increments_.started() || odom_bridging_) && !result_.feedback_fresh && imu_ok) {
    const double step_s = now_s - odom_last_integration_s_;
    odom_last_integration_s_ = now_s;
    wheel_increments_.restart();
    odom_bridging_ = true;
    if (step_s > 0.0) addOdometryStep(estimator_->imuTwist() * step_s, estimator_->imuTwist());
    result_.odometry_aided = true;
    return;
  }
  odom_bridging_ = false;
  WheelVector ds = WheelVector::Zero(n);
  switch (wheel_increments_.update(*model_, master_, ds)) {
    case WheelIncrements::Step::kNoFeedback:
    case WheelIncrements::Step::kWaiting:
      return;
    case WheelIncrements::Step::kStarted:
      odom_last_integration_s_ = now_s;
      return;
    case WheelIncrements::Step::kIncrements:
      break;
  }
  WheelVector rim = WheelVector::Zero(n);
  for (int i = 0; i < n; ++i) rim[i] = master_.wheel(i).rim_speed_mps;
  Twist dq = forwardKinematics(*model_, ds);  // body displacement of this step
  const double step_s = now_s - odom_last_integration_s_;
  odom_last_integration_s_ = now_s;
  // A wheel slips: its increments are not the body's motion; the IMU's twist (gyro yaw rate,
  // filtered velocity) over the step replaces them (docs/estimation.md, "Odometry").
  const bool aided = estimator_ && estimator_->odometryAided() && step_s > 0.0;
  if (aided) dq = estimator_->imuTwist() * step_s;
  result_.odometry_aided = aided;
  // The twist from the amplifiers' velocity estimate: one increment per period would be
  // tens of mm/s of quantisation noise at 1 kHz.
  addOdometryStep(dq, aided ? estimator_->imuTwist() : forwardKinematics(*model_, rim));
}

void DriveController::addOdometryStep(const Twist& dq, const Twist& twist) {
  addBodyDisplacement(odom_.x_m, odom_.y_m, odom_.yaw_rad, dq);
  odom_.distance_m += std::hypot(dq.x(), dq.y());
  odom_.twist = twist;
  ++odom_.updates;
}

}  // namespace master
}  // namespace kiwi_controller

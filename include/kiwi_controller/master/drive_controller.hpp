// One control cycle of the kiwi node, ROS-free: command gating (timeout, NaN/absurd
// rejection, fault stop and fresh-command rule), measured twist from wheel feedback,
// the core limiter, wheel references to the CAN master, wheel odometry.
// The ROS node (src/node/kiwi_controller_node.cpp) only moves data in and out.
#pragma once

#include "kiwi_controller/core/force_budget.hpp"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/estimation/slip_estimator.hpp"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/master/wheel_increments.hpp"

#include <atomic>
#include <cstdint>

namespace kiwi_controller {
namespace master {

struct DriveControllerConfig {
  double control_rate_hz = 100.0;
  double cmd_vel_timeout_s = 0.5;
  /// Commands beyond this multiple of the robot's own top speed are rejected as absurd:
  /// |(v_x, v_y)| > factor · v_max,linear or |ω| > factor · ω_max (docs/node.md).
  double absurd_command_factor = 10.0;
  /// While the measured twist is within this rim speed of the last limited twist (every
  /// wheel), the limiter continues from the last limited twist: the servo loops are
  /// tracking, and their lag must not slow the ramp (starting each step from a lagging
  /// measurement would cap the acceleration at what the velocity loops deliver from an
  /// error of a·dt). Beyond it (slip, a coasting faulted wheel, a push) the limiter starts
  /// from the measurement. 0 = always the measurement.
  double tracking_tolerance_mps = 0.05;
  /// Send each wheel its force budget every cycle (RPDO3: the planned force as torque
  /// feed-forward and the interval its current demand is clamped to), so no velocity-loop
  /// correction can push a wheel past friction (docs/node.md "Force limits"). false = the
  /// old behaviour: rim-speed references only, the amplifiers clamp at their current limit.
  bool force_limits = true;
  /// The clamp's μ as a fraction of the robot's μ: any combination of wheel forces inside
  /// the clamps keeps every wheel within fraction · μ · its load. Above the limiter's
  /// friction_safety, so the velocity loops keep room to track; (0, 1].
  double force_limit_friction_fraction = 0.9;
  /// In a fault stop the braking plan asks no drive force of a wheel that is not powered
  /// (Fault, restarting, disabled) and brakes with the others: towards zero twist while every
  /// drive reports, open loop towards the twist of least kinetic energy they can reach (their
  /// rims at rest, the rest coasting on the unpowered wheels; docs/node.md, Force limits).
  /// false = the plan assumes three wheels that follow it.
  bool fault_aware_braking = true;
};

std::string validate(const DriveControllerConfig& config);

/// The latest cmd_vel, written by the ROS callback thread and read by the control loop
/// without a lock (a sequence lock: one writer, one reader, retried on a torn read).
class CommandSlot {
 public:
  struct Command {
    Twist twist = Twist::Zero();
    double receipt_time_s = -1.0;  ///< steady clock; < 0: none yet
    std::uint64_t sequence = 0;    ///< 0: none yet
  };
  void write(const Twist& twist, double receipt_time_s);
  Command read() const;

 private:
  std::atomic<std::uint64_t> version_{0};
  std::atomic<double> vx_{0}, vy_{0}, wz_{0}, time_{-1.0};
  std::atomic<std::uint64_t> sequence_{0};
};

enum class DriveMode : std::uint8_t {
  kStarting,          ///< drives not yet all Operation enabled
  kWaitingForCommand, ///< ready; no command received since the bus became operational
  kDriving,
  kTimeoutStop,       ///< last command older than cmd_vel_timeout_s: braking to zero
  kFaultStop,         ///< a drive faulted: braking to zero, driving locked out
  /// The CoG left the support polygon (live mass properties): braking to zero with the last
  /// model that held, driving locked out until it is back inside and a fresh command arrives.
  kSupportStop,
};
const char* toString(DriveMode mode);

/// Planar pose of base_link in odom and the twist it moves with.
struct Odometry {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  Twist twist = Twist::Zero();       ///< body twist from encoder increments [m/s, m/s, rad/s]
  std::uint64_t updates = 0;         ///< integration steps so far
  double distance_m = 0.0;           ///< path length, for diagnostics
};

/// Results of one cycle, plain data (copied to the publisher thread).
struct CycleResult {
  double time_s = 0.0;
  DriveMode mode = DriveMode::kStarting;
  BusState bus_state = BusState::kStarting;
  /// After gating: 0 while stopping, except an open-loop fault stop with unpowered wheels and
  /// fault_aware_braking (the least-energy twist, DriveController::leastEnergyTwist).
  Twist requested_twist = Twist::Zero();
  Twist command_twist = Twist::Zero();    ///< the latest accepted cmd_vel
  Twist measured_twist = Twist::Zero();
  bool feedback_fresh = false;            ///< every wheel's TPDO1 is recent
  /// The limiter started from the measurement (true) or from the last limited twist
  /// (open loop: no fresh feedback, or the measurement is within tracking tolerance).
  bool measured_from_feedback = false;
  Twist feedback_twist = Twist::Zero();   ///< forward kinematics of the wheels' speeds
  LimiterOutput limiter;
  /// The wheels' force budget of this cycle (computed when force_limits is on).
  WheelForceBudget force_budget;
  bool force_budget_sent = false;
  /// A model switch left the twist unholdable: this cycle requested a stop instead of the
  /// command (DriveController::setModel).
  bool braking_to_holdable = false;
  /// The μ the limiter and the force budget used this cycle (before friction_safety) and the
  /// safety factor: the model's, or min(configured, μ̂) of the estimator (setEstimator).
  double friction_in_use = 0.0;
  double friction_safety = 1.0;
  /// The odometry integrated the IMU's twist instead of the encoders' this cycle (slip, or a
  /// wheel whose feedback stopped).
  bool odometry_aided = false;
  std::uint64_t command_sequence = 0;     ///< the command this cycle acted on
  double command_age_s = -1.0;
  /// Steady-clock durations of the cycle's parts: reading the bus (CanMaster::poll), the
  /// limiter and its bookkeeping, writing the frames (sendCycle). For the timing report.
  double poll_s = 0.0, compute_s = 0.0, send_s = 0.0;
};

class DriveController {
 public:
  /// The model must have dynamics (three wheels) and outlive the controller, as must the
  /// master; wheel i of the model is wheel i of the master.
  DriveController(const RobotModel& model, const DriveControllerConfig& config, CanMaster& master);

  /// nullptr when `twist` may be driven, else why not (a static string).
  const char* rejectCommand(const Twist& twist) const;

  /// The whole cycle: master.poll, gating, limiter, master.sendCycle, odometry.
  void cycle(double now_s, const CommandSlot::Command& latest);

  /// A dry run of the last cycle's limiter step and force budget into scratch storage:
  /// nothing the controller keeps changes, nothing is sent. The loop calls it while it waits
  /// for the next deadline, so that the cycle's code and data are back in the caches when the
  /// deadline comes (on a shared CPU other threads evict them between two cycles). No allocation.
  void warmUp();

  /// The model the next cycles use (a live mass-properties update): same wheels and
  /// kinematics, so the velocity space and the workspace stay; `model` must outlive its use.
  /// Call between cycles, from the loop's thread. No allocation. While driving, if the new
  /// model cannot hold the measured twist (turningReserve < 1), the controller requests a
  /// stop (the largest safe deceleration of the new space) until it can, then the command.
  void setModel(const RobotModel& model);
  const RobotModel& model() const { return *model_; }
  /// The model the limiter used in the last cycle: model() with the friction in use (an
  /// owned copy when that differs from model()'s).
  const RobotModel& limitModel() const { return *limit_model_; }

  /// The friction the next cycles use (before `friction_safety`), instead of the model's:
  /// μ may change between two cycles (a friction estimate, a live setting). A decrease that
  /// leaves the twist unholdable brakes to holdable, as setModel does. No allocation.
  /// Ignored while an estimator is set (it decides). friction_coefficient <= 0 = the model's.
  void setFriction(double friction_coefficient, double friction_safety);
  /// The slip estimator run each cycle after the wheels' feedback (nullptr: none): its μ in
  /// use and safety drive the limits of the same cycle, its IMU twist the odometry while a
  /// wheel slips. Must outlive its use; the caller feeds it samples (addSample) before cycle().
  void setEstimator(estimation::SlipEstimator* estimator) { estimator_ = estimator; }
  /// true: the support stop (DriveMode::kSupportStop) from the next cycle on; false ends it,
  /// and only commands received after `now_s` drive again.
  void setSupportStop(bool stop, double now_s);
  bool supportStop() const { return support_stop_; }

  const CycleResult& result() const { return result_; }
  const Odometry& odometry() const { return odom_; }
  const LimiterWorkspace& workspace() const { return workspace_; }
  double maxLinearSpeed_mps() const { return max_linear_speed_mps_; }
  double maxAngularSpeed_radps() const { return max_angular_speed_radps_; }
  double period_s() const { return period_s_; }

 private:
  void integrateOdometry(double now_s);
  void addOdometryStep(const Twist& body_displacement, const Twist& twist);
  void selectFriction(DriveMode mode);

  const RobotModel* model_;
  const RobotModel* limit_model_;
  RobotModel friction_model_;              ///< model_ with the friction in use; same size, no allocation
  const RobotModel* friction_source_ = nullptr;  ///< the model friction_model_ was copied from
  double set_friction_ = 0.0, set_safety_ = 1.0;  ///< setFriction (0: the model's)
  double last_usable_friction_ = -1.0;
  estimation::SlipEstimator* estimator_ = nullptr;
  double odom_last_integration_s_ = 0.0;
  DriveControllerConfig config_;
  bool support_stop_ = false;
  bool brake_to_holdable_ = false;
  double support_clear_since_s_ = -1e300;
  CanMaster& master_;
  double period_s_;
  double max_linear_speed_mps_ = 0.0;
  double max_angular_speed_radps_ = 0.0;
  LimiterWorkspace workspace_;
  LimiterInput input_;
  LimiterWorkspace warm_workspace_;  ///< warmUp()'s scratch
  LimiterOutput warm_limiter_;
  WheelForceBudget warm_budget_;
  CycleResult result_;
  Odometry odom_;
  Twist last_limited_twist_ = Twist::Zero();
  bool fault_latched_ = false;
  WheelIncrements wheel_increments_;
  bool odom_bridging_ = false;  ///< a wheel's feedback stopped: the IMU carries the pose
  double odom_last_time_s_ = 0.0;
  std::array<double, kMaxDrives> refs_mps_{};
  std::array<WheelForceCommand, kMaxDrives> forces_{};
  /// Sets unpowered_ from the drives' states (a fault stop with fault_aware_braking): how many.
  int markUnpowered();
  void addFaultedWheelRows();
  /// The twist of least kinetic energy that the powered wheels can reach from `twist` while
  /// the unpowered ones (faulted_wheel_rows_) make no force: the powered rims at rest
  /// (docs/node.md, Force limits). `twist` itself when the system is singular.
  Twist leastEnergyTwist(const Twist& twist) const;
  HalfSpaceSet faulted_wheel_rows_;
  std::array<bool, kMaxWheels> unpowered_{};  ///< per wheel, set by markUnpowered
};

}  // namespace master
}  // namespace kiwi_controller

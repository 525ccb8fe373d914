// The simulated robot (SimulatedRobot: firmware amplifiers, motors, a rigid body whose wheels
// slip) driven by the node's ROS-free master + DriveController on an InProcessBus, in lockstep
// on the simulator's clock: one physics step per call, a control cycle first whenever the
// simulated time is a multiple of the control period. What the node does on a real bus,
// without threads or sockets — the fault tests and the planner benchmark's physics episodes
// run on it.
#pragma once

#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/master/drive_controller.hpp"
#include "kiwi_controller/sim/simulated_robot.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace kiwi_controller {
namespace sim {

class LockstepStack {
 public:
  /// Given the master's end of the bus, returns the transport the master uses (the end
  /// itself, or a wrapper around it that the caller owns, such as a fault injector).
  using MasterTransport = std::function<can::Transport&(can::Transport& bus_end)>;

  /// Null and a one-line reason when the robot, the simulator's or the controller's
  /// parameters are invalid. The master's feedback timeout is five control periods (as the
  /// node's); the control rate must divide the physics rate.
  static std::unique_ptr<LockstepStack> create(const RobotModel& model, const SimParams& sim,
                                               const master::DriveControllerConfig& drive, std::string* error,
                                               const MasterTransport& master_transport = {});
  LockstepStack(const LockstepStack&) = delete;
  LockstepStack& operator=(const LockstepStack&) = delete;

  /// The master configuration create() uses: SimulatedRobot::masterConfigFor with the
  /// node's feedback timeout of five periods at `control_rate_hz`.
  static master::MasterConfig masterConfig(const RobotModel& model, const SimParams& sim, double control_rate_hz);

  /// One physics step; when a control cycle is due, first the cycle on the slot's latest
  /// command (then on_cycle, when set); after it on_imu when the IMU emitted.
  void step();
  /// True when the next step() starts with a control cycle.
  bool cycleDue() const { return robot_->timeNs() % cycle_period_ns_ == 0; }
  double now() const { return robot_->timeS(); }
  double controlPeriodS() const { return 1e-9 * static_cast<double>(cycle_period_ns_); }

  const RobotModel& model() const { return model_; }
  SimulatedRobot& robot() { return *robot_; }
  const SimulatedRobot& robot() const { return *robot_; }
  master::CanMaster& master() { return *master_; }
  master::DriveController& controller() { return *controller_; }
  const master::DriveController& controller() const { return *controller_; }
  master::CommandSlot& slot() { return slot_; }

  std::function<void()> on_cycle;
  /// After a physics step in which the simulated IMU (sim.imu.enabled) emitted a message:
  /// that message (IMU frame, faults applied), as kiwi_sim publishes it on imu/data.
  std::function<void(const ImuReading&)> on_imu;

 private:
  explicit LockstepStack(const RobotModel& model);

  RobotModel model_;
  can::InProcessBus bus_;
  std::unique_ptr<can::Transport> sim_end_, master_end_;
  std::unique_ptr<SimulatedRobot> robot_;
  std::unique_ptr<master::CanMaster> master_;
  std::unique_ptr<master::DriveController> controller_;
  master::CommandSlot slot_;
  std::int64_t cycle_period_ns_ = 10000000;
};

}  // namespace sim
}  // namespace kiwi_controller

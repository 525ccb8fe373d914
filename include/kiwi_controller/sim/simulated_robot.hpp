// The whole simulated robot: an AmplifierBank of three instances of the real amplifier
// firmware (firmware/src/kiwi_servo.c) driving brushed DC motors (R, L, kφ, gear) from one
// battery with internal resistance, quantised encoders, and the rigid-body plant. ROS-free.
//
// One step() = one physics period = one amplifier control period: the bank sees the
// plant's wheel angles and speeds, runs its control period (CAN frames, control ticks,
// PWM periods with the motors' electrical model; amplifier_bank.hpp), and the plant steps
// with the motors' mean torques. Before the plant steps, each wheel gets the floor's μ at its
// contact point (sim.friction_regions, FrictionMap); after it, the IMU (sim.imu) takes the
// step's motion and, every 1/rate_hz, emits a reading.
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/sim/amplifier_bank.hpp"
#include "kiwi_controller/sim/fault_injection.hpp"
#include "kiwi_controller/sim/friction_map.hpp"
#include "kiwi_controller/sim/imu_model.hpp"
#include "kiwi_controller/sim/plant.hpp"
#include "kiwi_controller/sim/sim_params.hpp"
#include "kiwi_servo/kiwi_servo.h"

#include <cstdint>
#include <memory>
#include <string>

namespace kiwi_controller {
namespace sim {

class SimulatedRobot {
 public:
  /// `bus` may be null (no CAN: the amplifiers stay in Pre-operational). The robot keeps
  /// the pointer; the transport must outlive it. Returns null and a one-line reason on
  /// invalid parameters or when the firmware rejects its configuration.
  static std::unique_ptr<SimulatedRobot> create(const RobotModel& model, const SimParams& params,
                                                can::Transport* bus, std::string* error);

  SimulatedRobot(const SimulatedRobot&) = delete;
  SimulatedRobot& operator=(const SimulatedRobot&) = delete;

  /// Advances one physics period (1 / physics_rate_hz).
  void step();

  double timeS() const { return bank_->timeS(); }
  std::int64_t timeNs() const { return bank_->timeNs(); }
  double stepS() const { return bank_->stepS(); }

  const RigidBodyPlant& plant() const { return plant_; }
  RigidBodyPlant& plant() { return plant_; }
  const MotorState& motor(int wheel) const { return bank_->motor(wheel); }
  double busVoltageV() const { return bank_->busVoltageV(); }
  /// Encoder counter of a wheel's motor at the plant's present wheel angle.
  std::uint32_t encoderCounts(int wheel) const;
  const kiwi_servo_t& amplifier(int wheel) const { return bank_->amplifier(wheel); }
  const kiwi_servo_config_t& amplifierConfig(int wheel) const { return bank_->amplifierConfig(wheel); }
  const SimParams& params() const { return params_; }
  std::uint64_t framesSent() const { return bank_->framesSent(); }
  std::uint64_t framesDropped() const { return bank_->framesRefused(); }
  const AmplifierBank& amplifiers() const { return *bank_; }

  /// The floor's μ by region (empty: the robot YAML's μ everywhere, the plant untouched).
  const FrictionMap& frictionMap() const { return friction_map_; }

  /// The IMU (sim.imu), null when sim.imu.enabled is false. Its reading() is the sensor's
  /// true output (noise, bias, clamping; no injected faults).
  const ImuModel* imu() const { return imu_.get(); }
  /// After step(): true when the IMU emits a message in this step (a sample period ended and
  /// no imu_silence is active); imuMessage() is what goes out, the imu_* faults applied.
  bool imuMessageDue() const { return imu_message_due_; }
  const ImuReading& imuMessage() const { return imu_message_; }

  /// Starts a fault injection (fault_injection.hpp) at the current simulated time; it
  /// ends by itself after its duration, or at a `clear`. A second injection of the same
  /// kind replaces the first. Empty, or a one-line reason it was refused (an imu_* fault
  /// without sim.imu.enabled).
  std::string injectFault(const FaultCommand& command);
  /// What the injections did so far (for tests and the node's log).
  using FaultCounters = AmplifierFaultCounters;
  const FaultCounters& faultCounters() const { return bank_->faultCounters(); }
  /// True while wheel's amplifier is powered off by a `restart`.
  bool amplifierPoweredOff(int wheel) const { return bank_->poweredOff(wheel); }

  /// The amplifier configuration the simulator derives from the robot and sim parameters.
  static kiwi_servo_config_t amplifierConfigFor(const RobotModel& model, const SimParams& params,
                                                int wheel);
  /// The bank (amplifiers, motors, battery) the simulator derives from them.
  static AmplifierBankConfig amplifierBankConfigFor(const RobotModel& model, const SimParams& params);
  /// The master's configuration for this robot: node ids first_node_id + i, the wheels'
  /// radii, the motor's gear, the simulated encoders' resolution (other fields default).
  static master::MasterConfig masterConfigFor(const RobotModel& model, const SimParams& params);

 private:
  SimulatedRobot(const RobotModel& model, const SimParams& params);

  void emitImu();

  SimParams params_;
  RigidBodyPlant plant_;
  std::unique_ptr<AmplifierBank> bank_;
  FrictionMap friction_map_;
  Eigen::Vector3d wheel_mu_ = Eigen::Vector3d::Zero();
  std::unique_ptr<ImuModel> imu_;
  bool imu_message_due_ = false;
  ImuReading imu_message_;
  bool imu_emitted_any_ = false;
  // End time of each imu_* fault (nan, freeze, silence, saturate); 0 = inactive.
  std::int64_t imu_fault_until_ns_[4] = {0, 0, 0, 0};
};

}  // namespace sim
}  // namespace kiwi_controller

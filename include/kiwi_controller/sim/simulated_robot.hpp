// The whole simulated robot: three instances of the real amplifier firmware
// (firmware/src/kiwi_servo.c) driving brushed DC motors (R, L, kφ, gear) from one battery
// with internal resistance, quantised encoders, and the rigid-body plant. ROS-free.
//
// One step() = one physics period = one amplifier control period:
//   1. CAN frames waiting on the bus are handed to every amplifier (each keeps its own);
//   2. kiwi_servo_control_tick() of each amplifier (velocity loop, state machine);
//   3. pwm_rate/physics_rate PWM periods: kiwi_servo_pwm_tick() (current loop) reads the
//      simulated current and bus voltage and sets the duties; then each armature current is
//      advanced exactly over the period (exponential, back-EMF frozen), the battery sags
//      with the bridges' supply current;
//   4. the plant steps with the mean motor torques.
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/sim/fault_injection.hpp"
#include "kiwi_controller/sim/plant.hpp"
#include "kiwi_controller/sim/sim_params.hpp"
#include "kiwi_servo/kiwi_servo.h"

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <string>

namespace kiwi_controller {
namespace sim {

/// Electrical state of one motor and its H-bridge.
struct MotorState {
  double current_A = 0.0;       ///< armature current, positive = forward torque
  double duty_a = 0.5, duty_b = 0.5;
  bool bridge_enabled = false;
  bool fault_line = false;
};

class SimulatedRobot {
 public:
  /// `bus` may be null (no CAN: the amplifiers stay in Pre-operational). The robot keeps
  /// the pointer; the transport must outlive it. Returns null and a one-line reason on
  /// invalid parameters or when the firmware rejects its configuration.
  static std::unique_ptr<SimulatedRobot> create(const RobotModel& model, const SimParams& params,
                                                can::Transport* bus, std::string* error);

  SimulatedRobot(const SimulatedRobot&) = delete;
  SimulatedRobot& operator=(const SimulatedRobot&) = delete;

  /// Advances one physics period (1 / physics_rate_Hz).
  void step();

  double timeS() const { return static_cast<double>(time_ns_) * 1e-9; }
  std::int64_t timeNs() const { return time_ns_; }
  double stepS() const { return static_cast<double>(step_ns_) * 1e-9; }

  const RigidBodyPlant& plant() const { return plant_; }
  RigidBodyPlant& plant() { return plant_; }
  const MotorState& motor(int wheel) const { return motors_[wheel]; }
  double busVoltageV() const { return bus_voltage_V_; }
  /// Encoder counter of a wheel's motor, as the firmware reads it.
  std::uint32_t encoderCounts(int wheel) const;
  const kiwi_servo_t& amplifier(int wheel) const { return amplifiers_[wheel]; }
  const kiwi_servo_config_t& amplifierConfig(int wheel) const { return amplifiers_[wheel].config; }
  const SimParams& params() const { return params_; }
  std::uint64_t framesSent() const { return frames_sent_; }
  std::uint64_t framesDropped() const { return frames_dropped_; }

  /// Starts a fault injection (fault_injection.hpp) at the current simulated time; it
  /// ends by itself after its duration, or at a `clear`. A second injection of the same
  /// kind replaces the first.
  void injectFault(const FaultCommand& command);
  /// What the injections did so far (for tests and the node's log).
  struct FaultCounters {
    std::uint64_t frames_silenced = 0;    ///< frames a silenced amplifier did not send
    std::uint64_t frames_dropped = 0;     ///< lost by `drop`, either direction
    std::uint64_t frames_duplicated = 0;  ///< delivered twice by `duplicate`
    std::uint64_t garbage_sent = 0;       ///< junk frames sent by `garbage`
    std::uint64_t restarts = 0;           ///< amplifier boots after a `restart`
  };
  const FaultCounters& faultCounters() const { return fault_counters_; }
  /// True while wheel's amplifier is powered off by a `restart`.
  bool amplifierPoweredOff(int wheel) const { return powered_off_[wheel]; }

  /// The amplifier configuration the simulator derives from the robot and sim parameters.
  static kiwi_servo_config_t amplifierConfigFor(const RobotModel& model, const SimParams& params,
                                                int wheel);

  /// Per-wheel HAL binding (the firmware's `user` pointer).
  struct Hal {
    SimulatedRobot* robot = nullptr;
    int wheel = 0;
  };

 private:
  SimulatedRobot(const RobotModel& model, const SimParams& params, can::Transport* bus);
  void electricalSubstep(double dt_s, std::array<double, kSimWheels>& torque_sum_Nm);
  bool active(std::int64_t until_ns) const { return time_ns_ < until_ns; }
  bool chance(double probability) { return probability > 0.0 && uniform_(rng_) < probability; }
  /// The bus as the faults see it: drop and duplicate, then the transport.
  bool transmit(const kiwi_can_frame_t& frame);
  void sendGarbage();
  void updatePower();

  SimParams params_;
  RigidBodyPlant plant_;
  can::Transport* bus_;
  std::array<kiwi_servo_t, kSimWheels> amplifiers_{};
  std::array<MotorState, kSimWheels> motors_{};
  std::array<std::unique_ptr<Hal>, kSimWheels> hal_;
  double bus_voltage_V_;
  std::int64_t time_ns_ = 0;
  std::int64_t step_ns_;
  int pwm_per_step_;
  std::uint64_t frames_sent_ = 0;
  std::uint64_t frames_dropped_ = 0;

  // Fault injection; times are simulated ns, "until" in the past = inactive.
  std::array<kiwi_servo_config_t, kSimWheels> configs_{};
  std::array<kiwi_servo_hal_t, kSimWheels> hals_{};
  std::array<std::int64_t, kSimWheels> silence_until_ns_{}, encoder_fault_until_ns_{}, overcurrent_until_ns_{},
      power_off_until_ns_{};
  std::array<bool, kSimWheels> powered_off_{};
  std::int64_t drop_until_ns_ = 0, duplicate_until_ns_ = 0, garbage_until_ns_ = 0;
  double drop_probability_ = 0.0, duplicate_probability_ = 0.0, garbage_rate_Hz_ = 0.0, garbage_due_ = 0.0;
  std::mt19937_64 rng_{0x6b69776946ULL};  // fixed seed: an injection run is reproducible
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  FaultCounters fault_counters_;
};

}  // namespace sim
}  // namespace kiwi_controller

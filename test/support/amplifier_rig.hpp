// Three firmware amplifiers (firmware/test/sim_amplifier.h: kiwi_servo_t + DC motor model)
// on a bus with the master, stepped in lockstep on a simulated clock: one master cycle,
// then one amplifier control tick (1 ms of PWM periods) per amplifier.
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/master/can_master.hpp"
#include "sim_amplifier.h"

#include <memory>
#include <vector>

namespace kiwi_test {

/// Gear ratio used with the firmware's reference motor: 1 m/s at the rim = 400 rad/s,
/// half its 800 rad/s no-load speed at 24 V.
constexpr double kRigGearRatio = 20.0;
constexpr double kRigWheelRadius_m = 0.05;

inline kiwi_controller::master::MasterConfig rigMasterConfig() {
  kiwi_controller::master::MasterConfig c;
  c.node_ids = {1, 2, 3};
  kiwi_controller::master::WheelScaling s;
  s.wheel_radius_m = kRigWheelRadius_m;
  s.gear_ratio = kRigGearRatio;
  s.encoder_counts_per_rev = 4096;
  c.scaling = {s, s, s};
  return c;
}

/// Ethon (config/ethon.yaml) with the rig's gear ratio, so the limiter's motor-torque
/// rows describe the rig's motors' speed range.
inline kiwi_controller::RobotParams rigRobotParams() {
  using namespace kiwi_controller;
  RobotParams p;
  p.wheels = kiwiLayout(0.30, 90.0, kRigWheelRadius_m, 1.0);
  p.mass_kg = 37.0;
  p.inertia_z_kgm2 = 20.0;
  p.cog_m = {-0.02, 0.02, 0.35};
  p.friction_coefficient = 0.26;
  p.friction_safety = 0.58;
  p.motor.voltage_V = 24.0;
  p.motor.speed_constant_Vs_per_rad = 0.2;
  p.motor.armature_resistance_ohm = 1.5;
  p.motor.gear_ratio = 1.0;
  p.motor.current_limit_A = 6.0;
  return p;
}

class AmplifierRig {
 public:
  /// `master_transport` and the amplifiers' transports are endpoints of one bus.
  AmplifierRig(std::vector<std::unique_ptr<kiwi_controller::can::Transport>> amplifier_ends)
      : ends_(std::move(amplifier_ends)) {
    for (std::size_t i = 0; i < ends_.size(); ++i) {
      amps_.push_back(std::make_unique<SimAmplifier>(static_cast<uint8_t>(i + 1)));
      amps_.back()->config.rpdo_timeout_ms = 100;
      amps_.back()->init();
      connected_.push_back(true);
    }
    forward();  // boot-up heartbeats
  }

  /// Delivers the bus's frames, runs `control_ticks` control ticks (1 ms each), sends what the amplifiers sent.
  void step(int control_ticks = 1) {
    kiwi_can_frame_t f;
    for (std::size_t i = 0; i < ends_.size(); ++i) {
      while (ends_[i]->receive(f, std::chrono::microseconds(0)) == kiwi_controller::can::Status::kOk)
        if (connected_[i]) amps_[i]->receive(f);
      amps_[i]->run_control_ticks(control_ticks);
    }
    forward();
  }

  /// Cut (false) or restore (true) amplifier i's CAN connection both ways.
  void setConnected(int i, bool connected) { connected_[i] = connected; }

  SimAmplifier& amp(int i) { return *amps_[i]; }
  int size() const { return static_cast<int>(amps_.size()); }

 private:
  void forward() {
    for (std::size_t i = 0; i < ends_.size(); ++i) {
      if (connected_[i])
        for (const auto& f : amps_[i]->tx) ends_[i]->send(f);
      amps_[i]->tx.clear();
    }
  }
  std::vector<std::unique_ptr<kiwi_controller::can::Transport>> ends_;
  std::vector<std::unique_ptr<SimAmplifier>> amps_;
  std::vector<bool> connected_;
};

}  // namespace kiwi_test

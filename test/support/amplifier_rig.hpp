// The master tests' rig: three of the firmware's reference amplifiers with their DC motors
// (sim::firmwareReferenceBank, nodes 1-3) on a bus with the master, and the master's and
// the limiter's view of them (gear 20, 5 cm wheels).
#pragma once

#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/sim/amplifier_bank.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>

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

/// The three amplifiers on `bus` (booted: their boot-up heartbeats are on the bus), for
/// lock-step use (step() once per millisecond of simulated time).
/// `edit` may change the firmware configuration first (e.g. one amplifier's rated torque).
inline std::unique_ptr<kiwi_controller::sim::AmplifierBank> rigAmplifiers(
    kiwi_controller::can::Transport& bus,
    const std::function<void(kiwi_controller::sim::AmplifierBankConfig&)>& edit = nullptr) {
  std::string error;
  kiwi_controller::sim::AmplifierBankConfig config = kiwi_controller::sim::firmwareReferenceBank(3);
  if (edit) edit(config);
  auto bank = kiwi_controller::sim::AmplifierBank::create(config, &bus, &error);
  EXPECT_TRUE(bank) << error;
  return bank;
}

}  // namespace kiwi_test

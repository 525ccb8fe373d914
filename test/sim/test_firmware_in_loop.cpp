// Three firmware instances (the real kiwi_servo.c) on an InProcessBus with the package's
// master (master::CanMaster, motor-shaft targets): NMT start, CiA 402 enable, velocity
// steps; wheels reach the references; the TPDO feedback matches the plant; the battery
// sags under load.
#include "kiwi_controller/can/in_process_bus.h"
#include "kiwi_controller/master/can_master.hpp"
#include "kiwi_controller/sim/simulated_robot.hpp"
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace {

struct Rig {
  can::InProcessBus bus;
  std::unique_ptr<can::Transport> robot_end = bus.connect();
  std::unique_ptr<can::Transport> master_end = bus.connect();
  RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  sim::SimParams params;
  std::unique_ptr<sim::SimulatedRobot> robot;
  std::unique_ptr<master::CanMaster> master;
  std::array<double, 3> targets_rad_s{};  ///< motor-shaft velocity references
  Rig() {
    std::string error;
    robot = sim::SimulatedRobot::create(model, params, robot_end.get(), &error);
    EXPECT_TRUE(robot) << error;
    master = std::make_unique<master::CanMaster>(sim::SimulatedRobot::masterConfigFor(model, params), *master_end);
  }
  /// One master cycle (read the feedback, send RPDO1s and SYNC), then one physics step.
  void cycle() {
    master->poll(robot->timeS());
    master->sendCycleMotorTargets(robot->timeS(), targets_rad_s.data());
    robot->step();
  }
  void run(double seconds) {
    const int n = static_cast<int>(std::lround(seconds / robot->stepS()));
    for (int k = 0; k < n; ++k) cycle();
  }
  bool enabled() const { return master->allOperational(); }
  std::uint32_t emcyCount() const {
    std::uint32_t n = 0;
    for (int i = 0; i < master->wheelCount(); ++i) n += master->wheel(i).emcy_count;
    return n;
  }
};

TEST(SimFirmwareInLoop, EnableThenVelocityStepsReachReferencesWithMatchingFeedback) {
  Rig rig;
  ASSERT_TRUE(rig.robot);
  // Enable: NMT start, then Shutdown → Switch on → Enable operation, one state per SYNC.
  int steps = 0;
  while (!rig.enabled() && steps < 100) {
    rig.cycle();
    ++steps;
  }
  ASSERT_TRUE(rig.enabled()) << "drive state " << rig.master->wheel(0).drive_state;
  EXPECT_LE(steps, 10);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(kiwi_servo_nmt_state(&rig.robot->amplifier(i)), KIWI_CO_NMT_STATE_OPERATIONAL);
    EXPECT_TRUE(rig.robot->motor(i).bridge_enabled);
  }
  EXPECT_EQ(rig.emcyCount(), 0u);

  // Velocity steps at the motor shaft [rad/s] (rim speeds 0.3, -0.15, 0.45 m/s). The
  // robot's 20 kg m² and 37 kg behind a 6 A current limit need about 1.5 s to follow.
  const std::array<std::array<double, 3>, 2> steps_rad_s = {{{6.0, -3.0, 9.0}, {-5.0, 7.0, 0.0}}};
  for (const auto& ref : steps_rad_s) {
    rig.targets_rad_s = ref;
    rig.run(2.5);
    const double gear = rig.model.params.motor.gear_ratio;
    const double cpr = rig.params.encoder_counts_per_rev;
    for (int i = 0; i < 3; ++i) {
      SCOPED_TRACE(i);
      const double plant_motor_rad_s = gear * rig.robot->plant().state().wheel_speed_rad_s(i);
      // 2 % plus 0.2 rad/s (1 cm/s at the rim) for the encoder-quantisation ripple
      EXPECT_NEAR(plant_motor_rad_s, ref[i], 0.02 * std::abs(ref[i]) + 0.2);
      // TPDO1 carries the encoder read by the control tick before the SYNC arrived, and the
      // master reads it one cycle later: at most three periods of motion plus one count
      // behind the counter now.
      const double counts_per_step = std::abs(plant_motor_rad_s) * rig.robot->stepS() * cpr / (2 * M_PI);
      const std::int32_t now = static_cast<std::int32_t>(rig.robot->encoderCounts(i));
      EXPECT_LE(std::abs(now - rig.master->wheel(i).position_inc), 3.0 * counts_per_step + 1.0);
      EXPECT_NEAR(rig.master->wheel(i).motor_speed_rad_s, plant_motor_rad_s, 0.3);
      EXPECT_NEAR(rig.master->wheel(i).bus_voltage_V, rig.robot->busVoltageV(), 0.05);
      EXPECT_FALSE(rig.robot->plant().contacts().slipping[i]);
    }
  }
  // Encoder quantisation: the count is floor(motor angle · cpr / 2π).
  const double angle = rig.robot->plant().state().wheel_angle_rad(0) * rig.model.params.motor.gear_ratio;
  EXPECT_EQ(static_cast<std::int32_t>(rig.robot->encoderCounts(0)),
            static_cast<std::int32_t>(std::floor(angle * rig.params.encoder_counts_per_rev / (2 * M_PI))));
}

TEST(SimFirmwareInLoop, BatterySagsUnderLoadAndTheAmplifiersCompensate) {
  Rig rig;
  ASSERT_TRUE(rig.robot);
  rig.run(0.05);
  ASSERT_TRUE(rig.enabled());
  EXPECT_NEAR(rig.robot->busVoltageV(), rig.params.battery_open_circuit_V, 1e-6);
  // A hard step: the velocity loops saturate at the current limit, the bridges draw power.
  rig.targets_rad_s = {40.0, 40.0, 40.0};  // pure rotation, 2 m/s rim
  double lowest = rig.params.battery_open_circuit_V;
  double highest_current = 0.0;
  for (int k = 0; k < 300; ++k) {
    rig.run(1e-3);
    lowest = std::min(lowest, rig.robot->busVoltageV());
    for (int i = 0; i < 3; ++i) highest_current = std::max(highest_current, std::abs(rig.robot->motor(i).current_A));
  }
  const double limit = rig.model.params.motor.current_limit_A;
  EXPECT_LE(highest_current, 1.05 * limit);
  EXPECT_GE(highest_current, 0.9 * limit);
  // Sag = R_int · I_supply; I_supply ≤ 3 · limit (duty difference ≤ 1).
  EXPECT_LT(lowest, rig.params.battery_open_circuit_V - 0.01);
  EXPECT_GT(lowest, rig.params.battery_open_circuit_V - rig.params.battery_internal_resistance_ohm * 3 * limit - 1e-6);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(kiwi_servo_fault_bits(&rig.robot->amplifier(i)), 0u);
}

TEST(SimFirmwareInLoop, WatchdogStopsTheRobotWhenTheMasterFallsSilent) {
  Rig rig;
  ASSERT_TRUE(rig.robot);
  rig.run(0.05);
  rig.targets_rad_s = {10.0, 10.0, 10.0};
  rig.run(0.5);
  ASSERT_TRUE(rig.enabled());
  // No SYNC, no RPDO from now on. After 100 ms each amplifier's watchdog starts its fault
  // reaction: ramp to standstill at the commissioned deceleration, hold, open the bridge.
  double longest_reaction_s = 0.0;
  for (int i = 0; i < 3; ++i) {
    const kiwi_servo_config_t& c = rig.robot->amplifierConfig(i);
    // the ramp starts from the reference the drive holds when the watchdog fires
    const double ramp_s = std::abs(rig.robot->amplifier(i).velocity_reference_rad_s) / c.quick_stop_decel_rad_s2;
    longest_reaction_s = std::max(longest_reaction_s, ramp_s + 1e-3 * c.fault_reaction_hold_ms);
  }
  int steps = 0;
  bool stopped_before_open = true;
  auto bridges_open = [&] {
    for (int i = 0; i < 3; ++i)
      if (rig.robot->motor(i).bridge_enabled) return false;
    return true;
  };
  for (; steps < 5000 && !bridges_open(); ++steps) {
    rig.robot->step();
    if (steps == 110) {
      for (int i = 0; i < 3; ++i)
        EXPECT_EQ(kiwi_servo_drive_state(&rig.robot->amplifier(i)), KIWI_CO402_FAULT_REACTION_ACTIVE) << i;
    }
  }
  stopped_before_open = rig.robot->plant().state().twist.norm() < 1e-3;
  const double open_s = steps * rig.robot->stepS();
  EXPECT_GE(open_s, 0.1 + 1e-3 * rig.robot->amplifierConfig(0).fault_reaction_hold_ms);
  EXPECT_LE(open_s, 0.1 + longest_reaction_s + 0.005);
  EXPECT_TRUE(stopped_before_open) << "twist " << rig.robot->plant().state().twist.transpose();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NE(kiwi_servo_fault_bits(&rig.robot->amplifier(i)) & KIWI_FAULT_CAN_TIMEOUT, 0u);
    EXPECT_FALSE(rig.robot->motor(i).bridge_enabled);
  }
}

}  // namespace
}  // namespace kiwi_controller

// Every fault: detection, reaction (motor off, fault line, statusword, EMCY
// content), reset refused while the cause persists and accepted after.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim_amplifier.h"

using kiwi_test::SimAmplifier;

namespace {

struct EmcyCheck {
  uint16_t code;
  uint8_t error_register;
  uint16_t fault_bits;
};

class FaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // These tests check detection, EMCY and reset with the immediate reaction (bridge off);
    // the quick-stop reaction of the default configuration is tested further down.
    a.config.quick_stop_fault_mask = 0u;
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 10000);  // 10 rad/s
    run_with_rpdo(0.1);
    ASSERT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED);
    a.tx.clear();
  }

  // keep the master's RPDO stream going (1 kHz) so the watchdog stays quiet
  void run_with_rpdo(double seconds, uint16_t controlword = KIWI_CW_CMD_ENABLE_OPERATION) {
    a.stream(seconds, controlword, velocity_mrad_s, mode);
  }

  void expect_single_emcy(const EmcyCheck &e) {
    const auto frames = a.frames_with_id(0x081);
    ASSERT_EQ(frames.size(), 1u);
    kiwi_co_emcy_t d{};
    ASSERT_EQ(kiwi_co_emcy_decode(&frames[0], 1, &d), KIWI_CO_OK);
    EXPECT_EQ(d.error_code, e.code);
    EXPECT_EQ(d.error_register, e.error_register);
    EXPECT_EQ(d.fault_bits, e.fault_bits);
    EXPECT_EQ(frames[0].data[5], 0u);
    EXPECT_EQ(frames[0].data[6], 0u);
    EXPECT_EQ(frames[0].data[7], 0u);
  }

  void expect_faulted(uint16_t fault_bits) {
    EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT);
    EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), fault_bits);
    EXPECT_TRUE(a.fault_line);
    EXPECT_FALSE(a.bridge_enabled);
    EXPECT_FLOAT_EQ(a.duty_a, 0.5f);
    EXPECT_FLOAT_EQ(a.duty_b, 0.5f);
    const uint16_t sw = a.statusword_via_can();
    EXPECT_EQ(sw & 0x4F, 0x08);
    EXPECT_EQ(sw & KIWI_SW_FAULT, KIWI_SW_FAULT);
    const auto t2 = a.frames_with_id(0x281);
    ASSERT_EQ(t2.size(), 1u);
    kiwi_co_tpdo2_t d{};
    ASSERT_EQ(kiwi_co_tpdo2_decode(&t2[0], 1, &d), KIWI_CO_OK);
    EXPECT_EQ(d.fault_bits, fault_bits);
  }

  // rising edge of controlword bit 7 (the RPDO stream keeps running)
  void fault_reset() {
    a.rpdo1(0x0000, velocity_mrad_s, mode);
    a.run_control_ticks(1);
    a.rpdo1(KIWI_CW_CMD_FAULT_RESET, velocity_mrad_s, mode);
    a.run_control_ticks(1);
    a.rpdo1(KIWI_CW_CMD_FAULT_RESET, velocity_mrad_s, mode);
  }

  void expect_reset_accepted() {
    EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
    EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), 0u);
    EXPECT_FALSE(a.fault_line);
    const auto frames = a.frames_with_id(0x081);
    ASSERT_EQ(frames.size(), 1u);  // "error reset" EMCY
    kiwi_co_emcy_t d{};
    ASSERT_EQ(kiwi_co_emcy_decode(&frames[0], 1, &d), KIWI_CO_OK);
    EXPECT_EQ(d.error_code, 0x0000u);
    EXPECT_EQ(d.error_register, 0u);
    EXPECT_EQ(d.fault_bits, 0u);
    // and the drive can be enabled again
    a.rpdo1(KIWI_CW_CMD_SHUTDOWN, 0, mode);
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, mode);
    EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED);
    EXPECT_TRUE(a.bridge_enabled);
  }

  SimAmplifier a{1};
  int32_t velocity_mrad_s = 10000;  // the master's reference, 10 rad/s
  int8_t mode = KIWI_CO_MODE_CSV;
};

}  // namespace

TEST_F(FaultTest, Overcurrent) {
  a.current_sensor_override = true;
  a.current_override_A = 9.0f;  // trip at 8 A
  a.pwm_period();
  // the PWM tick itself opens the bridge, before any control tick
  EXPECT_FALSE(a.bridge_enabled);
  a.run_control_ticks(1);
  expect_single_emcy({0x2310, 0x03, KIWI_FAULT_OVERCURRENT});
  a.tx.clear();
  // fault reaction active is visible until the next control tick
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  EXPECT_EQ(a.statusword_via_can() & 0x4F, 0x0F);
  a.run_control_ticks(1);
  a.tx.clear();
  expect_faulted(KIWI_FAULT_OVERCURRENT);

  a.tx.clear();
  fault_reset();  // sensor still reads 9 A
  expect_faulted(KIWI_FAULT_OVERCURRENT);
  EXPECT_TRUE(a.frames_with_id(0x081).empty());

  a.current_sensor_override = false;
  run_with_rpdo(0.005, 0x0000);
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

TEST_F(FaultTest, ShortCircuitTripsWithinOnePwmPeriod) {
  // the motor leads short (0.05 ohm, 10 uH) while the loop drives 5 A into a
  // blocked rotor: the current escapes the loop within one PWM period
  a.motor.params().rotor_locked = true;
  velocity_mrad_s = 400000;
  run_with_rpdo(0.02);
  ASSERT_NEAR(a.motor.current_A, 5.0, 0.1);
  a.motor.params().resistance_ohm = 0.05;
  a.motor.params().inductance_H = 10e-6;
  int first_over = -1, opened = -1;
  for (int k = 0; k < 40; ++k) {
    if (first_over < 0 && std::fabs(a.motor.current_A) >= 8.0) first_over = k;
    a.pwm_period();  // samples the current at the start of the period
    if (opened < 0 && !a.bridge_enabled) opened = k;
  }
  ASSERT_GE(first_over, 0);
  EXPECT_EQ(opened, first_over);  // the very PWM tick that saw >= 8 A
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_OVERCURRENT);
  expect_single_emcy({0x2310, 0x03, KIWI_FAULT_OVERCURRENT});
  EXPECT_NEAR(a.motor.current_A, 0.0, 1e-9);  // freewheeled out through the diodes
}

TEST_F(FaultTest, FollowingError) {
  mode = KIWI_CO_MODE_CSP;
  run_with_rpdo(0.01);
  a.tx.clear();
  const int32_t pos = kiwi_servo_position_inc(&a.servo);
  a.rpdo2(pos + 4096 + 200);  // more than one revolution away at once
  a.run_control_ticks(1);
  expect_single_emcy({0x8611, 0x21, KIWI_FAULT_FOLLOWING_ERROR});
  run_with_rpdo(0.002);
  a.tx.clear();
  expect_faulted(KIWI_FAULT_FOLLOWING_ERROR);
  EXPECT_EQ(a.statusword_via_can() & KIWI_SW_FOLLOWING_ERROR, KIWI_SW_FOLLOWING_ERROR);

  a.tx.clear();
  fault_reset();  // target still far away
  expect_faulted(KIWI_FAULT_FOLLOWING_ERROR);

  a.rpdo2(kiwi_servo_position_inc(&a.servo));  // master re-aligns its target
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

TEST_F(FaultTest, FollowingErrorWhenBlocked) {
  mode = KIWI_CO_MODE_CSP;
  run_with_rpdo(0.01);
  a.motor.params().rotor_locked = true;
  a.tx.clear();
  const int32_t start = kiwi_servo_position_inc(&a.servo);
  // target ramps at 20 rad/s (13 inc/ms) against a blocked rotor
  int ticks = 0;
  for (; ticks < 1000 && kiwi_servo_fault_bits(&a.servo) == 0; ++ticks) {
    a.rpdo2(start + static_cast<int32_t>(13.04 * ticks));
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSP);
    a.run_control_ticks(1);
  }
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_FOLLOWING_ERROR);
  // 4096 inc limit / 13.04 inc per tick = 314 ticks
  EXPECT_NEAR(ticks, 315, 3);
}

TEST_F(FaultTest, EncoderJump) {
  a.encoder_offset += 5000;  // 5000 inc in 1 ms is impossible (limit 1500)
  a.run_control_ticks(1);
  expect_single_emcy({0x7305, 0x21, KIWI_FAULT_ENCODER});
  EXPECT_LT(kiwi_servo_position_inc(&a.servo), 1000);  // the jump is not counted as motion
  run_with_rpdo(0.002);
  a.tx.clear();
  expect_faulted(KIWI_FAULT_ENCODER);

  // a chattering encoder: jumps keep coming, reset refused
  a.tx.clear();
  a.rpdo1(0x0000, velocity_mrad_s, mode);
  a.encoder_offset += 5000;
  a.run_control_ticks(1);
  a.rpdo1(KIWI_CW_CMD_FAULT_RESET, velocity_mrad_s, mode);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_ENCODER);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT);

  run_with_rpdo(0.005, 0x0000);  // the encoder is quiet again
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

TEST_F(FaultTest, EncoderInterfaceError) {
  a.encoder_ok = false;
  a.run_control_ticks(1);
  expect_single_emcy({0x7305, 0x21, KIWI_FAULT_ENCODER});
  run_with_rpdo(0.002, 0x0000);
  a.tx.clear();
  fault_reset();
  expect_faulted(KIWI_FAULT_ENCODER);
  a.encoder_ok = true;
  run_with_rpdo(0.002, 0x0000);
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

TEST_F(FaultTest, CanReferenceTimeoutWatchdog) {
  // last RPDO was at the end of SetUp; the timeout is 100 ms
  a.run_control_ticks(99);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), 0u);
  a.run_control_ticks(2);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_CAN_TIMEOUT);
  expect_single_emcy({0x8250, 0x11, KIWI_FAULT_CAN_TIMEOUT});
  a.run_control_ticks(1);
  a.tx.clear();
  expect_faulted(KIWI_FAULT_CAN_TIMEOUT);

  // one reset frame after the silence: the link is not proven alive yet
  a.run_control_ticks(50);
  a.rpdo1(KIWI_CW_CMD_FAULT_RESET, velocity_mrad_s, mode);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_CAN_TIMEOUT);
  // the stream is back: the next rising edge is accepted
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

TEST_F(FaultTest, WatchdogAcrossTimeBaseWrap) {
  SimAmplifier b(1);
  b.set_time_base(0xFFFFFFFFu - 30000u);  // wraps 30 ms after init
  ASSERT_EQ(b.init(), KIWI_SERVO_OK);
  b.enable();
  for (int k = 0; k < 80; ++k) {
    b.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION);
    b.run_control_ticks(1);
  }
  EXPECT_EQ(kiwi_servo_fault_bits(&b.servo), 0u);  // no false trip at the wrap
  b.run_control_ticks(99);
  EXPECT_EQ(kiwi_servo_fault_bits(&b.servo), 0u);
  b.run_control_ticks(2);
  EXPECT_EQ(kiwi_servo_fault_bits(&b.servo), KIWI_FAULT_CAN_TIMEOUT);
}

TEST_F(FaultTest, WatchdogInactiveOutsideOperationEnabled) {
  a.rpdo1(KIWI_CW_CMD_SWITCH_ON);  // disable operation
  a.run_s(1.0);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), 0u);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCHED_ON);
}

TEST_F(FaultTest, BusUndervoltage) {
  a.bus_voltage_V = 15.0;  // limit 17 V
  run_with_rpdo(0.003);
  expect_single_emcy({0x3220, 0x05, KIWI_FAULT_UNDERVOLTAGE});
  a.tx.clear();
  expect_faulted(KIWI_FAULT_UNDERVOLTAGE);
  EXPECT_EQ(a.statusword_via_can() & KIWI_SW_VOLTAGE_ENABLED, 0);

  a.bus_voltage_V = 17.3;  // above the limit but inside the 0.5 V hysteresis
  run_with_rpdo(0.01, 0x0000);
  a.tx.clear();
  fault_reset();
  expect_faulted(KIWI_FAULT_UNDERVOLTAGE);

  a.bus_voltage_V = 19.0;
  run_with_rpdo(0.01, 0x0000);
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

TEST_F(FaultTest, BusOvervoltage) {
  a.bus_voltage_V = 31.0;  // limit 30 V
  run_with_rpdo(0.003);
  expect_single_emcy({0x3210, 0x05, KIWI_FAULT_OVERVOLTAGE});
  a.tx.clear();
  expect_faulted(KIWI_FAULT_OVERVOLTAGE);

  a.bus_voltage_V = 29.7;
  run_with_rpdo(0.01, 0x0000);
  a.tx.clear();
  fault_reset();
  expect_faulted(KIWI_FAULT_OVERVOLTAGE);

  a.bus_voltage_V = 25.2;
  run_with_rpdo(0.01, 0x0000);
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

TEST_F(FaultTest, TwoFaultsPartialReset) {
  a.bus_voltage_V = 31.0;
  a.encoder_offset += 9000;
  run_with_rpdo(0.003);
  const auto frames = a.frames_with_id(0x081);
  ASSERT_EQ(frames.size(), 2u);  // one EMCY per fault, in detection order
  kiwi_co_emcy_t d{};
  ASSERT_EQ(kiwi_co_emcy_decode(&frames[0], 1, &d), KIWI_CO_OK);
  EXPECT_EQ(d.error_code, 0x7305u);
  EXPECT_EQ(d.fault_bits, KIWI_FAULT_ENCODER);
  ASSERT_EQ(kiwi_co_emcy_decode(&frames[1], 1, &d), KIWI_CO_OK);
  EXPECT_EQ(d.error_code, 0x3210u);
  EXPECT_EQ(d.error_register, 0x25u);  // generic | voltage | profile
  EXPECT_EQ(d.fault_bits, KIWI_FAULT_ENCODER | KIWI_FAULT_OVERVOLTAGE);

  // encoder cause gone, over-voltage not: only the encoder bit clears
  a.tx.clear();
  fault_reset();
  expect_faulted(KIWI_FAULT_OVERVOLTAGE);
  a.bus_voltage_V = 24.0;
  run_with_rpdo(0.01, 0x0000);
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

TEST_F(FaultTest, FaultSurvivesNmtResetNode) {
  a.bus_voltage_V = 31.0;
  run_with_rpdo(0.003);
  a.bus_voltage_V = 24.0;
  a.nmt(KIWI_CO_NMT_RESET_NODE, 1);
  a.nmt(KIWI_CO_NMT_START, 1);
  a.run_control_ticks(5);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_OVERVOLTAGE);
  EXPECT_TRUE(a.fault_line);
  a.tx.clear();
  fault_reset();
  expect_reset_accepted();
}

// ---- The fault reaction of the default configuration: quick-stop ramp, hold, bridge off ----

namespace {

class FaultReactionTest : public ::testing::Test {
 protected:
  static constexpr float kDecel_rad_s2 = 2000.0f;  // the default quick-stop ramp
  static constexpr double kSpeed_rad_s = 200.0;
  static constexpr int32_t kSpeed_mrad_s = 200000;

  void SetUp() override {
    ASSERT_EQ(a.config.quick_stop_decel_rad_s2, 2000.0f);  // kDecel_rad_s2
    ASSERT_EQ(a.config.fault_reaction_hold_ms, 200u);
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    a.stream(0.5, KIWI_CW_CMD_ENABLE_OPERATION, kSpeed_mrad_s);
    ASSERT_NEAR(a.motor.omega_rad_s, kSpeed_rad_s, 2.0);
    a.tx.clear();
  }

  // Runs control ticks until the drive is in Fault (at most `limit_s`); returns the time.
  double run_until_fault(double limit_s) {
    const int n = static_cast<int>(limit_s * a.config.control_rate_hz);
    for (int k = 0; k < n; ++k) {
      if (kiwi_servo_drive_state(&a.servo) == KIWI_CO402_FAULT) return k / double(a.config.control_rate_hz);
      a.run_control_ticks(1);
    }
    return -1.0;
  }

  // Runs `ticks` control ticks; returns the largest speed against the start direction.
  double run_tracking_reverse_peak(int ticks) {
    double reverse_peak = 0.0;
    for (int k = 0; k < ticks; ++k) {
      a.run_control_ticks(1);
      reverse_peak = std::max(reverse_peak, -a.motor.omega_rad_s);
    }
    return reverse_peak;
  }

  SimAmplifier a{1};
};

}  // namespace

TEST_F(FaultReactionTest, ReferenceTimeoutRampsToStandstillHoldsThenOpens) {
  a.run_control_ticks(101);  // watchdog 100 ms after the last RPDO
  ASSERT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_CAN_TIMEOUT);
  EXPECT_EQ(a.frames_with_id(0x081).size(), 1u);  // the EMCY at once, not after the ramp
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  EXPECT_TRUE(a.bridge_enabled);
  EXPECT_TRUE(a.fault_line);
  EXPECT_EQ(a.statusword_via_can() & 0x4F, 0x0F);
  // The ramp: 200 rad/s at 2000 rad/s^2 = 0.1 s; halfway the motor is near 100 rad/s
  // (the PI without acceleration feed-forward lags by ~5 ms).
  a.run_control_ticks(50);
  EXPECT_NEAR(a.motor.omega_rad_s, kSpeed_rad_s - kDecel_rad_s2 * 0.05, 15.0);
  // Held at standstill: the integrator's braking current undershoots a little (< 10 % of
  // the start speed) and settles well inside the 200 ms hold.
  EXPECT_LT(run_tracking_reverse_peak(50 + 150), 0.1 * kSpeed_rad_s);
  EXPECT_LT(std::fabs(a.motor.omega_rad_s), 2.0);
  EXPECT_TRUE(a.bridge_enabled);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  // Fault (bridge off) once the ramp has been at zero for the 200 ms hold.
  const double t = run_until_fault(1.0);
  ASSERT_GE(t, 0.0);
  EXPECT_NEAR(0.25 + t, 0.1 + 0.2, 0.003);
  EXPECT_FALSE(a.bridge_enabled);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_CAN_TIMEOUT);
}

TEST_F(FaultReactionTest, EncoderFaultRampsOnTheBackEmfSpeed) {
  a.encoder_ok = false;
  a.run_control_ticks(1);
  ASSERT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_ENCODER);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  EXPECT_TRUE(a.bridge_enabled);
  // The reported speed is now (V - R I - L dI/dt) / kphi through its 2 ms low-pass: it
  // trails the motor by about the ramp times 2 ms (4 rad/s here).
  a.run_control_ticks(40);
  EXPECT_NEAR(kiwi_servo_velocity_rad_s(&a.servo), a.motor.omega_rad_s, 6.0);
  EXPECT_NEAR(a.motor.omega_rad_s, kSpeed_rad_s - kDecel_rad_s2 * 0.041, 15.0);
  EXPECT_LT(run_tracking_reverse_peak(60 + 150), 0.1 * kSpeed_rad_s);
  EXPECT_LT(std::fabs(a.motor.omega_rad_s), 3.0);  // standstill without an encoder
  const double t = run_until_fault(1.0);
  ASSERT_GE(t, 0.0);
  EXPECT_NEAR(0.251 + t, 0.1 + 0.2, 0.005);
  EXPECT_FALSE(a.bridge_enabled);
}

TEST(FaultReaction, EncoderFaultWithoutMotorDataOpensAtOnce) {
  SimAmplifier a(1);
  a.config.motor_resistance_ohm = 0.0f;  // no back-EMF estimate
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  a.stream(0.2, KIWI_CW_CMD_ENABLE_OPERATION, 100000);
  a.encoder_ok = false;
  a.run_control_ticks(1);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_ENCODER);
  EXPECT_FALSE(a.bridge_enabled);
  a.run_control_ticks(1);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT);
}

TEST_F(FaultReactionTest, OvercurrentDuringTheRampOpensAtOnce) {
  a.run_control_ticks(101);
  ASSERT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  a.current_sensor_override = true;
  a.current_override_A = 9.0f;  // trip at 8 A
  a.pwm_period();
  EXPECT_FALSE(a.bridge_enabled);
  a.run_control_ticks(2);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_CAN_TIMEOUT | KIWI_FAULT_OVERCURRENT);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT);
  EXPECT_FALSE(a.bridge_enabled);
}

TEST(FaultReaction, ConfigRefusesAReactionThePowerStageCannotRun) {
  const uint16_t bad_masks[] = {KIWI_FAULT_OVERCURRENT, 0x40u};
  for (uint16_t mask : bad_masks) {
    SimAmplifier a(1);
    a.config.quick_stop_fault_mask = mask;
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_CONFIG) << "mask " << mask;
  }
  SimAmplifier b(1);
  b.config.motor_kphi_V_s_per_rad = -0.03f;
  EXPECT_EQ(b.init(), KIWI_SERVO_ERR_CONFIG);
  SimAmplifier c(1);
  c.config.quick_stop_fault_mask = KIWI_FAULT_UNDERVOLTAGE;  // a legal choice
  EXPECT_EQ(c.init(), KIWI_SERVO_OK);
}

TEST_F(FaultReactionTest, TakesOnlyTargetsNearerStandstillThanItsRamp) {
  a.encoder_ok = false;  // the reaction runs; the master's RPDOs keep coming
  a.stream(0.001, KIWI_CW_CMD_ENABLE_OPERATION, kSpeed_mrad_s);
  ASSERT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  // A target above the ramp (the master's old speed) is not taken: the ramp goes on.
  a.stream(0.02, KIWI_CW_CMD_ENABLE_OPERATION, kSpeed_mrad_s);
  EXPECT_NEAR(a.servo.velocity_reference_rad_s, kSpeed_rad_s - kDecel_rad_s2 * 0.021, 1.0);
  // A reversed target is not taken either.
  a.stream(0.01, KIWI_CW_CMD_ENABLE_OPERATION, -50000);
  EXPECT_NEAR(a.servo.velocity_reference_rad_s, kSpeed_rad_s - kDecel_rad_s2 * 0.031, 1.0);
  // A target nearer standstill on the same side is taken (the master's braking path), and
  // the ramp goes on from there: the drive never stops later than either would.
  a.stream(0.001, KIWI_CW_CMD_ENABLE_OPERATION, 50000);
  EXPECT_NEAR(a.servo.velocity_reference_rad_s, 50.0, 0.01);
  a.stream(0.01, KIWI_CW_CMD_ENABLE_OPERATION, 50000);
  EXPECT_NEAR(a.servo.velocity_reference_rad_s, 50.0 - kDecel_rad_s2 * 0.01, 0.01);
  a.stream(0.001, KIWI_CW_CMD_ENABLE_OPERATION, 0);
  EXPECT_EQ(a.servo.velocity_reference_rad_s, 0.0f);
}

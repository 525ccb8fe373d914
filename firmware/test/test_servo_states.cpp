// Firmware init, NMT and CiA 402 behaviour, seen through the CAN frames it
// sends and the HAL outputs it drives.
#include <gtest/gtest.h>

#include <memory>

#include "sim_amplifier.h"

using kiwi_test::SimAmplifier;

namespace {

uint16_t state_bits(uint16_t sw) { return sw & KIWI_SW_STATE_MASK; }

}  // namespace

TEST(ServoInit, DefaultConfigAccepted) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  EXPECT_EQ(kiwi_servo_nmt_state(&a.servo), KIWI_CO_NMT_STATE_PRE_OPERATIONAL);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
  EXPECT_FALSE(a.bridge_enabled);
  EXPECT_FALSE(a.fault_line);
  EXPECT_FLOAT_EQ(a.duty_a, 0.5f);
  EXPECT_FLOAT_EQ(a.duty_b, 0.5f);
  // exactly one frame: the boot-up heartbeat
  ASSERT_EQ(a.tx.size(), 1u);
  EXPECT_EQ(a.tx[0].id, 0x701u);
  EXPECT_EQ(a.tx[0].dlc, 1u);
  EXPECT_EQ(a.tx[0].data[0], 0x00u);
}

TEST(ServoInit, ControlRateBounds) {
  for (uint32_t rate : {500u, 1000u, 2000u, 3000u}) {
    SimAmplifier a(1);
    a.config.control_rate_hz = rate;
    a.config.pwm_rate_hz = 24000;
    a.config.velocity_estimator_bandwidth_rad_s = 0.4f * rate;  // must stay < rate
    EXPECT_EQ(a.init(), KIWI_SERVO_OK) << rate;
  }
  for (uint32_t rate : {0u, 499u, 3001u, 10000u}) {
    SimAmplifier a(1);
    a.config.control_rate_hz = rate;
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_CONTROL_RATE) << rate;
    EXPECT_TRUE(a.tx.empty());
  }
}

TEST(ServoInit, RejectsBadArguments) {
  {
    SimAmplifier a(0);
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_NODE_ID);
  }
  {
    SimAmplifier a(128);
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_NODE_ID);
  }
  {
    SimAmplifier a(1);
    a.config.pwm_rate_hz = 3999;  // < 4 x 1 kHz
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_PWM_RATE);
  }
  {
    SimAmplifier a(1);
    a.hal.now_us = nullptr;
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_HAL);
  }
  {
    SimAmplifier a(1);
    a.config.overcurrent_trip_A = a.config.current_limit_A;  // trip must exceed the limit
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_CONFIG);
  }
  {
    SimAmplifier a(1);
    a.config.velocity_estimator_bandwidth_rad_s = 1500.0f;  // unstable at 1 kHz
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_CONFIG);
  }
  SimAmplifier a(1);
  EXPECT_EQ(kiwi_servo_init(nullptr, &a.config, &a.hal), KIWI_SERVO_ERR_NULL);
  EXPECT_EQ(kiwi_servo_init(&a.servo, nullptr, &a.hal), KIWI_SERVO_ERR_NULL);
  // a context that failed init ignores every entry point
  a.config.node_id = 0;
  EXPECT_EQ(a.init(), KIWI_SERVO_ERR_NODE_ID);
  a.nmt(KIWI_CO_NMT_START);
  a.sync();
  a.run_control_ticks(200);
  EXPECT_TRUE(a.tx.empty());
  EXPECT_FLOAT_EQ(a.duty_a, -1.0f);
}

TEST(ServoNmt, HeartbeatPeriodAndState) {
  SimAmplifier a(2);
  a.config.heartbeat_period_ms = 100;
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.tx.clear();
  a.run_s(1.0005);
  auto hb = a.frames_with_id(0x702);
  ASSERT_EQ(hb.size(), 10u);
  for (const auto &f : hb) EXPECT_EQ(f.data[0], 0x7Fu);
  a.nmt(KIWI_CO_NMT_START, 2);
  a.tx.clear();
  a.run_s(0.2);
  hb = a.frames_with_id(0x702);
  ASSERT_EQ(hb.size(), 2u);
  EXPECT_EQ(hb[0].data[0], 0x05u);
}

TEST(ServoNmt, HeartbeatAcrossTimeBaseWrap) {
  SimAmplifier a(1);
  a.set_time_base(0xFFFFFFFFu - 250000u);  // wraps 0.25 s in
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.tx.clear();
  a.run_s(1.0005);
  EXPECT_EQ(a.frames_with_id(0x701).size(), 10u);
}

TEST(ServoNmt, PdosOnlyInOperational) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.tx.clear();
  a.sync();
  a.rpdo1(KIWI_CW_CMD_SHUTDOWN);
  EXPECT_TRUE(a.tx.empty());
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);

  a.nmt(KIWI_CO_NMT_START, 2);  // other node: ignored
  EXPECT_EQ(kiwi_servo_nmt_state(&a.servo), KIWI_CO_NMT_STATE_PRE_OPERATIONAL);
  a.nmt(KIWI_CO_NMT_START, 0);  // broadcast
  EXPECT_EQ(kiwi_servo_nmt_state(&a.servo), KIWI_CO_NMT_STATE_OPERATIONAL);
  a.rpdo1(KIWI_CW_CMD_SHUTDOWN);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_READY_TO_SWITCH_ON);
  a.tx.clear();
  a.sync();
  ASSERT_EQ(a.tx.size(), 2u);
  EXPECT_EQ(a.tx[0].id, 0x181u);
  EXPECT_EQ(a.tx[1].id, 0x281u);
  kiwi_co_tpdo2_t t2{};
  ASSERT_EQ(kiwi_co_tpdo2_decode(&a.tx[1], 1, &t2), KIWI_CO_OK);
  EXPECT_EQ(t2.bus_voltage_mV, 24000u);
  EXPECT_EQ(t2.fault_bits, 0u);

  a.nmt(KIWI_CO_NMT_ENTER_PRE_OPERATIONAL, 1);
  EXPECT_EQ(kiwi_servo_nmt_state(&a.servo), KIWI_CO_NMT_STATE_PRE_OPERATIONAL);
  // leaving Operational disables the drive (0x6007 "disable voltage")
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
  a.nmt(KIWI_CO_NMT_STOP, 1);
  EXPECT_EQ(kiwi_servo_nmt_state(&a.servo), KIWI_CO_NMT_STATE_STOPPED);
  a.tx.clear();
  a.sync();
  EXPECT_TRUE(a.tx.empty());
  a.nmt(KIWI_CO_NMT_START, 1);
  EXPECT_EQ(kiwi_servo_nmt_state(&a.servo), KIWI_CO_NMT_STATE_OPERATIONAL);
}

TEST(ServoNmt, StopWhileEnabledSwitchesMotorOff) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  ASSERT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED);
  EXPECT_TRUE(a.bridge_enabled);
  a.nmt(KIWI_CO_NMT_STOP, 0);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
  EXPECT_FALSE(a.bridge_enabled);
}

TEST(ServoNmt, ResetNodeAndResetCommunication) {
  SimAmplifier a(4);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  a.stream(0.1, KIWI_CW_CMD_ENABLE_OPERATION, 20000);
  ASSERT_GT(kiwi_servo_position_inc(&a.servo), 100);

  a.tx.clear();
  a.nmt(KIWI_CO_NMT_RESET_COMMUNICATION, 4);
  ASSERT_EQ(a.tx.size(), 1u);
  EXPECT_EQ(a.tx[0].id, 0x704u);
  EXPECT_EQ(a.tx[0].data[0], 0x00u);
  EXPECT_EQ(kiwi_servo_nmt_state(&a.servo), KIWI_CO_NMT_STATE_PRE_OPERATIONAL);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
  EXPECT_GT(kiwi_servo_position_inc(&a.servo), 100);  // application kept

  a.run_s(0.05);
  a.tx.clear();
  a.nmt(KIWI_CO_NMT_RESET_NODE, 0);
  ASSERT_EQ(a.tx.size(), 1u);
  EXPECT_EQ(a.tx[0].id, 0x704u);
  EXPECT_EQ(a.tx[0].data[0], 0x00u);
  EXPECT_EQ(kiwi_servo_nmt_state(&a.servo), KIWI_CO_NMT_STATE_PRE_OPERATIONAL);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
  EXPECT_EQ(kiwi_servo_position_inc(&a.servo), 0);  // application restarted
  EXPECT_FALSE(a.bridge_enabled);
}

// Every command-driven transition, with the statusword read over CAN and the
// bridge state that must go with it.
TEST(ServoCia402, AllTransitionsByControlword) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.nmt(KIWI_CO_NMT_START, 1);
  struct Step {
    uint16_t controlword;
    uint16_t expected_state_bits;
    bool bridge;
    const char *what;
  };
  const Step steps[] = {
      {0x000F, 0x0040, false, "SOD + enable operation: illegal, ignored"},
      {0x0007, 0x0040, false, "SOD + switch on: illegal, ignored"},
      {0x0006, 0x0021, false, "2: shutdown"},
      {0x0000, 0x0040, false, "7: disable voltage"},
      {0x0006, 0x0021, false, "2"},
      {0x0002, 0x0040, false, "7: quick stop"},
      {0x0006, 0x0021, false, "2"},
      {0x0007, 0x0023, false, "3: switch on"},
      {0x0006, 0x0021, false, "6: shutdown"},
      {0x0007, 0x0023, false, "3"},
      {0x0000, 0x0040, false, "10: disable voltage"},
      {0x0006, 0x0021, false, "2"},
      {0x0007, 0x0023, false, "3"},
      {0x0002, 0x0040, false, "10: quick stop"},
      {0x0006, 0x0021, false, "2"},
      {0x0007, 0x0023, false, "3"},
      {0x000F, 0x0027, true, "4: enable operation"},
      {0x0007, 0x0023, false, "5: disable operation"},
      {0x000F, 0x0027, true, "4"},
      {0x0006, 0x0021, false, "8: shutdown"},
      {0x000F, 0x0027, true, "3+4: switch on + enable operation"},
      {0x0000, 0x0040, false, "9: disable voltage"},
      {0x0006, 0x0021, false, "2"},
      {0x000F, 0x0027, true, "3+4"},
      {0x0080, 0x0027, true, "fault reset without fault: ignored"},
      {0x0002, 0x0007, true, "11: quick stop"},
      {0x0006, 0x0007, true, "shutdown in quick stop: ignored"},
      {0x000F, 0x0027, true, "16: enable operation"},
      {0x0002, 0x0007, true, "11"},
      {0x0000, 0x0040, false, "12: disable voltage"},
  };
  for (const Step &s : steps) {
    a.rpdo1(s.controlword);
    a.run_control_ticks(2);
    const uint16_t sw = a.statusword_via_can();
    EXPECT_EQ(state_bits(sw), s.expected_state_bits) << s.what;
    EXPECT_EQ(a.bridge_enabled, s.bridge) << s.what;
    EXPECT_EQ(sw & KIWI_SW_REMOTE, KIWI_SW_REMOTE);
    EXPECT_EQ(sw & KIWI_SW_VOLTAGE_ENABLED, KIWI_SW_VOLTAGE_ENABLED);
    EXPECT_EQ(sw & KIWI_SW_FAULT, 0);
  }
}

TEST(ServoCia402, QuickStopRampsToZeroAndStays) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  a.stream(0.3, KIWI_CW_CMD_ENABLE_OPERATION, 50000);  // 50 rad/s
  ASSERT_NEAR(a.motor.omega_rad_s, 50.0, 1.0);
  a.stream(0.010, KIWI_CW_CMD_QUICK_STOP, 50000);
  // 2000 rad/s^2 ramp: 10 ms after the command the reference is at 30 rad/s,
  // the motor follows with the loop's lag
  EXPECT_NEAR(a.servo.velocity_reference_rad_s, 30.0, 2.1);
  EXPECT_LT(a.motor.omega_rad_s, 45.0);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_QUICK_STOP_ACTIVE);
  a.stream(0.2, KIWI_CW_CMD_QUICK_STOP, 50000);
  EXPECT_NEAR(a.servo.velocity_reference_rad_s, 0.0, 1e-6);
  EXPECT_NEAR(a.motor.omega_rad_s, 0.0, 0.5);
  EXPECT_EQ(state_bits(a.statusword_via_can()), 0x0007);
  EXPECT_TRUE(a.bridge_enabled);  // holds zero speed
  a.stream(0.3, KIWI_CW_CMD_ENABLE_OPERATION, 50000);
  EXPECT_NEAR(a.motor.omega_rad_s, 50.0, 1.0);
}

TEST(ServoPdo, Tpdo1ContentAndTpdo2Divider) {
  SimAmplifier a(3);
  a.config.tpdo2_sync_divider = 4;
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, -30000);  // -30 rad/s
  a.tx.clear();
  for (int k = 0; k < 300; ++k) {
    a.run_control_ticks(1);
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, -30000);
    a.sync();
  }
  EXPECT_EQ(a.frames_with_id(0x183).size(), 300u);
  const auto t2frames = a.frames_with_id(0x283);
  EXPECT_EQ(t2frames.size(), 75u);
  kiwi_co_tpdo1_t t1{};
  ASSERT_EQ(kiwi_co_tpdo1_decode(&a.frames_with_id(0x183).back(), 3, &t1), KIWI_CO_OK);
  EXPECT_NEAR(t1.velocity_actual_drad_s, -300, 5);  // 0.1 rad/s units
  const double expected_inc = a.motor.theta_rad / (2 * M_PI) * 4096;
  EXPECT_NEAR(t1.position_actual_inc, expected_inc, 2.0);
  EXPECT_EQ(t1.statusword & KIWI_SW_STATE_MASK, 0x0027);
  EXPECT_EQ(t1.statusword & KIWI_SW_FOLLOWS_TARGET, KIWI_SW_FOLLOWS_TARGET);
  kiwi_co_tpdo2_t t2{};
  ASSERT_EQ(kiwi_co_tpdo2_decode(&t2frames.back(), 3, &t2), KIWI_CO_OK);
  EXPECT_EQ(t2.bus_voltage_mV, 24000u);
  EXPECT_NEAR(t2.current_actual_mA, a.motor.current_A * 1000.0, 30.0);
  EXPECT_EQ(t2.current_demand_mA,
            kiwi_co_round_sat_i16(kiwi_servo_current_reference_A(&a.servo) * 1000.0f));
}

// No global state: three amplifiers on one simulated bus, independent.
TEST(ServoPdo, ThreeAmplifiersOneProcess) {
  std::unique_ptr<SimAmplifier> amps[3];
  for (int n = 0; n < 3; ++n) {
    amps[n].reset(new SimAmplifier(static_cast<uint8_t>(n + 1)));
    ASSERT_EQ(amps[n]->init(), KIWI_SERVO_OK);
    amps[n]->nmt(KIWI_CO_NMT_START, 0);
  }
  const int32_t velocity_mrad_s[3] = {10000, -20000, 30000};
  for (auto &a : amps) {
    a->rpdo1(KIWI_CW_CMD_SHUTDOWN);
    a->rpdo1(KIWI_CW_CMD_ENABLE_OPERATION);
  }
  for (int k = 0; k < 400; ++k) {
    for (int n = 0; n < 3; ++n) {
      kiwi_co_rpdo1_t p{KIWI_CW_CMD_ENABLE_OPERATION, velocity_mrad_s[n], KIWI_CO_MODE_CSV};
      kiwi_can_frame_t f;
      ASSERT_EQ(kiwi_co_rpdo1_encode(&f, static_cast<uint8_t>(n + 1), &p), KIWI_CO_OK);
      for (auto &b : amps) b->receive(f);  // one bus: every node sees every frame
    }
    for (auto &a : amps) a->run_control_ticks(1);
  }
  for (int n = 0; n < 3; ++n) {
    EXPECT_NEAR(amps[n]->motor.omega_rad_s, velocity_mrad_s[n] * 1e-3, 0.5) << n;
    amps[n]->tx.clear();
    amps[n]->sync();
    ASSERT_EQ(amps[n]->tx.size(), 2u);
    EXPECT_EQ(amps[n]->tx[0].id, 0x181u + n);
  }
}

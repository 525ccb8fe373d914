// Closed-loop behaviour against the double-precision motor model
// (test/dc_motor_model.h, reference motor of firmware/README.md):
//  - current loop step, rotor locked:      10-90 % rise < 0.6 ms, overshoot < 5 %
//  - velocity loop step 0 -> 20 rad/s:     10-90 % rise < 15 ms, overshoot < 22 %,
//                                          |error| < 0.3 rad/s after 150 ms
//  - bus-voltage compensation, 25.2 V vs 19 V: effective P gain within +-5 %,
//    current-loop rise time within +-5 %; uncompensated both move by ~V ratio.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "sim_amplifier.h"

using kiwi_test::DcMotorParams;
using kiwi_test::SimAmplifier;

namespace {

struct StepMetrics {
  double rise_time_s;  // 10 % -> 90 % of the final value
  double overshoot;    // (peak - final) / final
  double final_value;
};

// Linear interpolation between samples for the crossing times.
StepMetrics step_metrics(const std::vector<double> &y, double dt, double final_value) {
  std::vector<double> y0(1, 0.0);  // the step starts from 0 at t = 0
  y0.insert(y0.end(), y.begin(), y.end());
  auto crossing = [&](double level) {
    for (size_t k = 1; k < y0.size(); ++k)
      if (y0[k - 1] < level && y0[k] >= level)
        return dt * ((k - 1) + (level - y0[k - 1]) / (y0[k] - y0[k - 1]));
    return 1e9;
  };
  double peak = 0;
  for (double v : y) peak = std::max(peak, v);
  return {crossing(0.9 * final_value) - crossing(0.1 * final_value),
          (peak - final_value) / final_value, final_value};
}

// Current loop alone (outer loop not ticking), rotor locked, 0 -> 2 A.
StepMetrics current_step(double bus_V, bool compensation) {
  DcMotorParams m;
  m.rotor_locked = true;
  SimAmplifier a(1, m);
  a.config.bus_voltage_compensation = compensation;
  a.bus_voltage_V = bus_V;
  EXPECT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  a.control_ticks_enabled = false;
  a.servo.current_reference_A = 2.0f;  // what the velocity loop would write
  std::vector<double> i;
  for (int k = 0; k < 100; ++k) {  // 5 ms
    a.pwm_period();
    i.push_back(a.motor.current_A);
  }
  EXPECT_NEAR(i.back(), 2.0, 0.02);
  return step_metrics(i, 1.0 / a.config.pwm_rate_hz, 2.0);
}

StepMetrics velocity_step(double bus_V, double target_rad_s, double *error_after_150ms) {
  SimAmplifier a(1);
  a.bus_voltage_V = bus_V;
  EXPECT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  std::vector<double> w;
  double worst = 0;
  const int32_t mrad_s = static_cast<int32_t>(target_rad_s * 1000);
  for (int k = 0; k < 300; ++k) {  // 300 ms, RPDO at 1 kHz like the node
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, mrad_s);
    for (uint32_t j = 0; j < a.pwm_per_control(); ++j) {
      a.pwm_period();
      w.push_back(a.motor.omega_rad_s);
      if (k >= 150) worst = std::max(worst, std::fabs(a.motor.omega_rad_s - target_rad_s));
    }
  }
  if (error_after_150ms) *error_after_150ms = worst;
  return step_metrics(w, 1.0 / a.config.pwm_rate_hz, target_rad_s);
}

// Effective proportional gain of the velocity loop as the motor sees it:
// motor volts in the first PWM period after a velocity error appears (all
// integrators at zero, rotor at rest) per rad/s of error.
double effective_velocity_gain_V_per_rad_s(double bus_V, bool compensation) {
  SimAmplifier a(1);
  a.config.bus_voltage_compensation = compensation;
  a.config.velocity_gains.type = KIWI_SERVO_CTRL_P;
  a.bus_voltage_V = bus_V;
  EXPECT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 10000);  // 10 rad/s error
  // run to just after the control tick, then one PWM period
  while (a.servo.current_reference_A == 0.0f) a.pwm_period();
  a.pwm_period();
  const double motor_V = (a.duty_a - a.duty_b) * bus_V;
  return motor_V / 10.0;
}

}  // namespace

TEST(CurrentLoop, StepResponse) {
  const StepMetrics s = current_step(24.0, true);
  std::printf("[ metrics  ] current step 2 A @24 V: rise %.3f ms, overshoot %.2f %%\n",
              s.rise_time_s * 1e3, s.overshoot * 100);
  EXPECT_LT(s.rise_time_s, 0.6e-3);
  EXPECT_GT(s.rise_time_s, 0.2e-3);  // not faster than the PI design allows
  EXPECT_LT(s.overshoot, 0.05);
}

TEST(CurrentLoop, LimitAndAntiWindup) {
  // velocity error huge: the reference is clamped at 5 A, and after the error
  // reverses the current follows without a wind-up delay
  DcMotorParams m;
  m.rotor_locked = true;
  SimAmplifier a(1, m);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  for (int k = 0; k < 200; ++k) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 500000);
    a.run_control_ticks(1);
  }
  EXPECT_NEAR(a.motor.current_A, 5.0, 0.05);
  EXPECT_NEAR(kiwi_servo_current_reference_A(&a.servo), 5.0f, 1e-4);
  EXPECT_EQ(a.statusword_via_can() & KIWI_SW_INTERNAL_LIMIT, KIWI_SW_INTERNAL_LIMIT);
  int ticks = 0;
  for (; ticks < 100 && a.motor.current_A > -4.5; ++ticks) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, -500000);
    a.run_control_ticks(1);
  }
  EXPECT_LE(ticks, 2);  // reverses within 2 ms despite 200 ms at the limit
}

TEST(VelocityLoop, StepResponse) {
  double err = 0;
  const StepMetrics s = velocity_step(24.0, 20.0, &err);
  std::printf("[ metrics  ] velocity step 20 rad/s @24 V: rise %.2f ms, overshoot %.2f %%, "
              "|error| after 150 ms %.3f rad/s\n",
              s.rise_time_s * 1e3, s.overshoot * 100, err);
  EXPECT_LT(s.rise_time_s, 15e-3);
  EXPECT_GT(s.rise_time_s, 5e-3);
  EXPECT_LT(s.overshoot, 0.22);
  EXPECT_LT(err, 0.3);
}

TEST(VelocityLoop, LoadTorqueRejected) {
  SimAmplifier a(1);
  a.motor.params().load_torque_Nm = 0.05;  // 1.7 A worth of load
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  for (int k = 0; k < 400; ++k) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 30000);
    a.run_control_ticks(1);
  }
  EXPECT_NEAR(a.motor.omega_rad_s, 30.0, 0.3);  // integral action
  EXPECT_NEAR(a.motor.current_A, 0.05 / 0.03, 0.1);
}

// Controller structure of the velocity loop under a 0.03 N m load (1 A):
// P and PD keep the error load_current / kp = 1 A / 0.1 = 10 rad/s, PI and
// PID remove it.
TEST(VelocityLoop, PPiPdPidSelectable) {
  const kiwi_servo_controller_t types[] = {KIWI_SERVO_CTRL_P, KIWI_SERVO_CTRL_PI,
                                           KIWI_SERVO_CTRL_PD, KIWI_SERVO_CTRL_PID};
  const double expected_rad_s[] = {20.0, 30.0, 20.0, 30.0};
  for (int t = 0; t < 4; ++t) {
    SimAmplifier a(1);
    a.config.velocity_gains.type = types[t];
    a.config.velocity_gains.kd = 0.0002f;
    a.motor.params().load_torque_Nm = 0.03;
    a.motor.params().viscous_Nm_s_per_rad = 0.0;
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    a.stream(0.6, KIWI_CW_CMD_ENABLE_OPERATION, 30000);
    EXPECT_NEAR(a.motor.omega_rad_s, expected_rad_s[t], 0.4) << "type " << t;
  }
}

TEST(VelocityLoop, DirectionReversalThroughZero) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  for (int k = 0; k < 300; ++k) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 40000);
    a.run_control_ticks(1);
  }
  EXPECT_NEAR(a.motor.omega_rad_s, 40.0, 0.3);
  EXPECT_GT(a.duty_a, 0.5f);
  for (int k = 0; k < 300; ++k) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, -40000);
    a.run_control_ticks(1);
  }
  EXPECT_NEAR(a.motor.omega_rad_s, -40.0, 0.3);
  EXPECT_LT(a.duty_a, 0.5f);  // negative voltage: duty_a < duty_b
  EXPECT_NEAR(a.duty_a + a.duty_b, 1.0f, 1e-6);
}

TEST(VelocityLoop, ControlRateConfigurable) {
  for (uint32_t rate : {500u, 2000u}) {
    SimAmplifier a(1);
    a.config.control_rate_hz = rate;
    a.config.velocity_estimator_bandwidth_rad_s = 0.4f * rate;
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    for (uint32_t k = 0; k < rate / 2; ++k) {  // 0.5 s
      a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 25000);
      a.run_control_ticks(1);
    }
    EXPECT_NEAR(a.motor.omega_rad_s, 25.0, 0.5) << rate;
  }
}

TEST(PositionLoop, TracksRampInCsp) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable(KIWI_CO_MODE_CSP);
  // 15 rad/s ramp = 9.78 inc per 1 ms tick, with the velocity feed-forward
  const double inc_per_tick = 15.0 / (2 * M_PI) * 4096 / 1000.0;
  for (int k = 1; k <= 500; ++k) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSP);
    a.rpdo2(static_cast<int32_t>(std::lround(inc_per_tick * k)), 15000);
    a.run_control_ticks(1);
  }
  const double target = inc_per_tick * 500;
  EXPECT_NEAR(kiwi_servo_position_inc(&a.servo), target, 20.0);
  EXPECT_NEAR(a.motor.omega_rad_s, 15.0, 0.5);
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), 0u);
  // hold: the target stops, the motor stops on it
  for (int k = 0; k < 300; ++k) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSP);
    a.rpdo2(static_cast<int32_t>(std::lround(target)), 0);
    a.run_control_ticks(1);
  }
  EXPECT_NEAR(kiwi_servo_position_inc(&a.servo), target, 3.0);
}

// Ramp of 10 rad/s without feed-forward: a P (or PD) position loop lags by
// v / kp = 10 / 40 rad = 163 inc; the integral of PID removes the lag.
TEST(PositionLoop, PPdPidSelectable) {
  const double inc_per_tick = 10.0 / (2 * M_PI) * 4096 / 1000.0;
  for (kiwi_servo_controller_t type : {KIWI_SERVO_CTRL_P, KIWI_SERVO_CTRL_PD, KIWI_SERVO_CTRL_PID}) {
    SimAmplifier a(1);
    a.config.position_gains.type = type;
    a.config.position_gains.kd = 0.05f;
    a.config.position_gains.ki = 400.0f;
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable(KIWI_CO_MODE_CSP);
    double lag_inc = 0;
    for (int k = 1; k <= 800; ++k) {
      a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSP);
      a.rpdo2(static_cast<int32_t>(std::lround(inc_per_tick * k)));
      a.run_control_ticks(1);
      lag_inc = inc_per_tick * k - kiwi_servo_position_inc(&a.servo);
    }
    if (type == KIWI_SERVO_CTRL_PID)
      EXPECT_NEAR(lag_inc, 0.0, 3.0);
    else
      EXPECT_NEAR(lag_inc, 163.0, 5.0) << type;
  }
}

TEST(BusCompensation, EffectiveGainConstantOverBattery) {
  const double full_V = 25.2, low_V = 19.0;
  const double comp_full = effective_velocity_gain_V_per_rad_s(full_V, true);
  const double comp_low = effective_velocity_gain_V_per_rad_s(low_V, true);
  const double raw_full = effective_velocity_gain_V_per_rad_s(full_V, false);
  const double raw_low = effective_velocity_gain_V_per_rad_s(low_V, false);
  std::printf("[ metrics  ] P gain V/(rad/s): compensated %.4f @25.2 V, %.4f @19 V; "
              "uncompensated %.4f, %.4f\n", comp_full, comp_low, raw_full, raw_low);
  // design value: kp_vel * (kp_cur + ki_cur * T_pwm) = 0.1 * 1.25 V per rad/s
  EXPECT_NEAR(comp_full, 0.125, 0.125 * 0.05);
  EXPECT_NEAR(comp_low / comp_full, 1.0, 0.05);
  // without compensation the gain follows the battery: 19 / 25.2 = 0.754
  EXPECT_NEAR(raw_low / raw_full, low_V / full_V, 0.01);
  EXPECT_NEAR(raw_full, 0.125 * full_V / 24.0, 0.002);
}

TEST(BusCompensation, ClosedLoopRiseTimeConstantOverBattery) {
  const double full_V = 25.2, low_V = 19.0;
  const StepMetrics cf = current_step(full_V, true), cl = current_step(low_V, true);
  const StepMetrics uf = current_step(full_V, false), ul = current_step(low_V, false);
  double e1 = 0, e2 = 0;
  const StepMetrics vf = velocity_step(full_V, 20.0, &e1), vl = velocity_step(low_V, 20.0, &e2);
  std::printf("[ metrics  ] current rise ms: comp %.3f/%.3f, uncomp %.3f/%.3f (25.2/19 V); "
              "velocity rise ms comp %.2f/%.2f\n",
              cf.rise_time_s * 1e3, cl.rise_time_s * 1e3, uf.rise_time_s * 1e3,
              ul.rise_time_s * 1e3, vf.rise_time_s * 1e3, vl.rise_time_s * 1e3);
  EXPECT_NEAR(cl.rise_time_s / cf.rise_time_s, 1.0, 0.05);
  EXPECT_NEAR(vl.rise_time_s / vf.rise_time_s, 1.0, 0.05);
  EXPECT_NEAR(vl.overshoot, vf.overshoot, 0.02);
  // uncompensated, the loop at 19 V is clearly slower (gain x 0.754)
  EXPECT_GT(ul.rise_time_s / uf.rise_time_s, 1.15);
}

// csv targets from a 100 Hz master: the reference ramps over the 10 ms between RPDOs
// instead of stepping, and reaches each target at the end of its period.
TEST(VelocityLoop, TargetsFromASlowerMasterAreInterpolated) {
  SimAmplifier a(1, DcMotorParams{});
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  for (int target_mrad_s : {0, 0, 10000, 20000}) {  // two periods to learn the rate, then a ramp
    a.rpdo1(0x000F, target_mrad_s);
    a.sync();
    if (target_mrad_s == 10000) {
      a.run_control_ticks(5);  // half of the 10 ms period
      EXPECT_NEAR(a.servo.velocity_reference_rad_s, 5.0, 0.01);
      a.run_control_ticks(5);
      EXPECT_NEAR(a.servo.velocity_reference_rad_s, 10.0, 1e-4);
    } else {
      a.run_control_ticks(10);
    }
  }
  EXPECT_NEAR(a.servo.velocity_reference_rad_s, 20.0, 1e-4);
  EXPECT_NEAR(a.servo.target_period_s, 0.010f, 1e-4);
  // Off: a step.
  a.config.interpolate_velocity_target = false;
  SimAmplifier b(1, DcMotorParams{});
  b.config.interpolate_velocity_target = false;
  ASSERT_EQ(b.init(), KIWI_SERVO_OK);
  b.enable();
  b.rpdo1(0x000F, 0);
  b.run_control_ticks(10);
  b.rpdo1(0x000F, 10000);
  b.run_control_ticks(1);
  EXPECT_NEAR(b.servo.velocity_reference_rad_s, 10.0, 1e-4);
}

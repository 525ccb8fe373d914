// Force budget (RPDO3): torque offset and per-wheel torque limits in the velocity loop,
// against the motor model. Reference motor: kphi = 0.03 Nm/A, rated torque 150 mNm, so
// 1 per mille = 5 mA and 1000 per mille = the 5 A current limit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "sim_amplifier.h"

using kiwi_test::DcMotorParams;
using kiwi_test::SimAmplifier;

namespace {

constexpr double kAmpsPerPermille = 0.005;

float demand(const SimAmplifier &a) { return kiwi_servo_current_reference_A(&a.servo); }

// One master cycle per control tick: RPDO1, then RPDO3, then the tick.
void stream_budget(SimAmplifier &a, double seconds, int32_t velocity_mrad_s, int16_t offset,
                   uint16_t positive, uint16_t negative, std::vector<float> *demands = nullptr,
                   uint16_t controlword = KIWI_CW_CMD_ENABLE_OPERATION) {
  const long ticks = static_cast<long>(seconds * a.config.control_rate_hz + 0.5);
  for (long k = 0; k < ticks; ++k) {
    a.rpdo1(controlword, velocity_mrad_s);
    a.rpdo3(offset, positive, negative);
    a.run_control_ticks(1);
    if (demands) demands->push_back(demand(a));
  }
}

struct Step {
  double peak_rad_s;
  double overshoot;  // (peak - target) / target
};

Step step_of(const std::vector<double> &w, double target) {
  const double peak = *std::max_element(w.begin(), w.end());
  return {peak, (peak - target) / target};
}

}  // namespace

TEST(ForceBudget, InitValidatesRatedTorque) {
  {
    SimAmplifier a(1);
    EXPECT_EQ(a.config.rated_torque_mNm, 150u);  // kphi * current_limit_A
    EXPECT_EQ(a.init(), KIWI_SERVO_OK);
    EXPECT_NEAR(a.servo.current_per_permille_A, kAmpsPerPermille, 1e-9);
    EXPECT_FALSE(a.servo.torque_budget_held);
  }
  {
    SimAmplifier a(1);
    a.config.motor_kphi_V_s_per_rad = 0.0f;  // no torque constant: torques mean nothing
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_CONFIG);
    a.config.rated_torque_mNm = 0;  // ... unless there is no torque interface
    EXPECT_EQ(a.init(), KIWI_SERVO_OK);
  }
  {
    SimAmplifier a(1);
    a.config.motor_kphi_V_s_per_rad = 1e-38f;  // the rated current would overflow
    EXPECT_EQ(a.init(), KIWI_SERVO_ERR_CONFIG);
  }
  {
    SimAmplifier a(1);
    a.config.rated_torque_mNm = 300;
    a.config.motor_kphi_V_s_per_rad = 0.06f;
    EXPECT_EQ(a.init(), KIWI_SERVO_OK);
    EXPECT_NEAR(a.servo.current_per_permille_A, 0.005, 1e-9);  // 300 mNm / 0.06 / 1000
  }
}

// A velocity error the PI answers far beyond the budget: the demand is the budget's
// bound, in each direction its own, in csv and csp.
TEST(ForceBudget, DemandStaysWithinAsymmetricLimits) {
  DcMotorParams m;
  m.rotor_locked = true;
  SimAmplifier a(1, m);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  std::vector<float> d;
  stream_budget(a, 0.2, 500000, 0, 400, 200, &d);  // +2 A, -1 A
  const float pos_A = static_cast<float>(400 * a.servo.current_per_permille_A);
  const float neg_A = static_cast<float>(200 * a.servo.current_per_permille_A);
  EXPECT_NEAR(pos_A, 2.0f, 1e-5);
  EXPECT_NEAR(neg_A, 1.0f, 1e-5);
  EXPECT_LE(*std::max_element(d.begin(), d.end()), pos_A);
  EXPECT_GE(*std::min_element(d.begin(), d.end()), 0.0f);
  EXPECT_EQ(demand(a), pos_A);  // exactly the clamp
  EXPECT_NEAR(a.motor.current_A, 2.0, 0.05);
  EXPECT_EQ(a.statusword_via_can() & KIWI_SW_INTERNAL_LIMIT, KIWI_SW_INTERNAL_LIMIT);
  kiwi_co_tpdo2_t t2{};
  ASSERT_EQ(kiwi_co_tpdo2_decode(&a.frames_with_id(0x281).at(0), 1, &t2), KIWI_CO_OK);
  EXPECT_EQ(t2.current_demand_mA, 2000);

  d.clear();
  stream_budget(a, 0.2, -500000, 0, 400, 200, &d);
  EXPECT_GE(*std::min_element(d.begin(), d.end()), -neg_A);
  EXPECT_EQ(demand(a), -neg_A);
  EXPECT_NEAR(a.motor.current_A, -1.0, 0.05);

  // A limit above the configured current limit is the current limit.
  stream_budget(a, 0.05, 500000, 0, 2000, 65535);
  EXPECT_EQ(demand(a), a.config.current_limit_A);
  stream_budget(a, 0.05, -500000, 0, 2000, 65535);
  EXPECT_EQ(demand(a), -a.config.current_limit_A);
  // Both limits 0: no torque at all, whatever the error.
  stream_budget(a, 0.02, 500000, 0, 0, 0);
  EXPECT_EQ(demand(a), 0.0f);
  EXPECT_NEAR(a.motor.current_A, 0.0, 0.02);

  // csp: the position loop's velocity reference goes through the same clamp.
  SimAmplifier b(1, m);
  ASSERT_EQ(b.init(), KIWI_SERVO_OK);
  b.enable(KIWI_CO_MODE_CSP);
  for (int k = 0; k < 100; ++k) {
    b.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSP);
    b.rpdo2(-2000);  // 3 rad behind the locked rotor, within the following-error limit
    b.rpdo3(0, 600, 300);
    b.run_control_ticks(1);
    ASSERT_GE(demand(b), -1.5f - 1e-5f);
    ASSERT_LE(demand(b), 3.0f + 1e-5f);
  }
  EXPECT_NEAR(demand(b), -1.5f, 1e-5);
  EXPECT_EQ(kiwi_servo_fault_bits(&b.servo), 0u);
}

// The offset is added to the PI's output: with no velocity error the demand is the offset,
// and under a load the offset carries it so the integrator is left with the residual only.
TEST(ForceBudget, OffsetIsAdded) {
  DcMotorParams locked;
  locked.rotor_locked = true;
  for (int16_t offset : {300, -300, -32768}) {
    SimAmplifier a(1, locked);
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    stream_budget(a, 0.05, 0, offset, 1000, 1000);  // target 0 at standstill: error 0
    const double expected_A = std::max(-5.0, std::min(5.0, offset * kAmpsPerPermille));
    EXPECT_NEAR(demand(a), expected_A, 1e-5) << offset;
    EXPECT_NEAR(a.motor.current_A, expected_A, 0.02) << offset;
    EXPECT_NEAR(a.servo.velocity_pid.integral, 0.0f, 1e-6) << offset;
  }
  // 0.03 Nm load = 1 A at 30 rad/s: without an offset the integrator supplies the 1 A, with
  // a 200 per mille (1 A) offset it stays near zero and the demand is still 1 A.
  for (int16_t offset : {0, 200}) {
    SimAmplifier a(1);
    a.motor.params().load_torque_Nm = 0.03;
    a.motor.params().viscous_Nm_s_per_rad = 0.0;
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    stream_budget(a, 0.6, 30000, offset, 1000, 1000);
    EXPECT_NEAR(a.motor.omega_rad_s, 30.0, 0.3) << offset;
    EXPECT_NEAR(demand(a), 1.0f, 0.05) << offset;
    EXPECT_NEAR(a.servo.velocity_pid.integral, offset == 0 ? 1.0f : 0.0f, 0.05) << offset;
  }
  // A wrong offset is corrected within the budget: offset +1.5 A, range [-0.5 A, +2 A], no
  // load. Holding standstill needs an integral of -1.5 A, beyond the -0.5 A bound itself:
  // the integrator's range is the budget minus the offset, [-2 A, +0.5 A].
  {
    SimAmplifier a(1);
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    stream_budget(a, 0.5, 0, 300, 400, 100);
    EXPECT_NEAR(a.servo.velocity_pid.integral, -1.5f, 0.02);
    EXPECT_NEAR(demand(a), 0.0f, 0.02);
    EXPECT_NEAR(a.motor.omega_rad_s, 0.0, 0.3);
  }
}

// Anti-windup with the asymmetric range. (a) The positive limit is 0 for 300 ms under a
// 20 rad/s error: the integrator does not wind, and after the release the step is the same
// as a fresh one. (b) A 0.5 A budget holds the acceleration to 500 rad/s^2 for 40 ms: the
// approach to the target overshoots less than the unclamped step (17.4 %), not more.
TEST(ForceBudget, AntiWindupNoOvershootAfterLongClamp) {
  auto run = [](uint16_t clamp_permille, double clamp_s, std::vector<double> *w) {
    SimAmplifier a(1);
    EXPECT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    if (clamp_s > 0) {
      for (long k = 0; k < static_cast<long>(clamp_s * 1000); ++k) {
        stream_budget(a, 0.001, 20000, 0, clamp_permille, 1000);
        w->push_back(a.motor.omega_rad_s);
      }
    }
    float integral_at_release = a.servo.velocity_pid.integral;
    for (int k = 0; k < 300; ++k) {
      stream_budget(a, 0.001, 20000, 0, 1000, 1000);
      w->push_back(a.motor.omega_rad_s);
    }
    return integral_at_release;
  };
  std::vector<double> fresh, held, limited;
  run(1000, 0, &fresh);
  const float integral_held = run(0, 0.3, &held);
  run(100, 0.04, &limited);
  const Step s_fresh = step_of(fresh, 20.0);
  // (a): nothing moved while the limit was 0, then the same response
  for (int k = 0; k < 300; ++k) ASSERT_EQ(held[k], 0.0) << k;
  const Step s_held = step_of(std::vector<double>(held.begin() + 300, held.end()), 20.0);
  const Step s_limited = step_of(limited, 20.0);
  std::printf("[ metrics  ] overshoot: fresh step %.2f %%, after 300 ms at limit 0 %.2f %%, "
              "with a 0.5 A budget for 40 ms %.2f %%\n",
              s_fresh.overshoot * 100, s_held.overshoot * 100, s_limited.overshoot * 100);
  EXPECT_EQ(integral_held, 0.0f);
  EXPECT_NEAR(s_held.overshoot, s_fresh.overshoot, 0.005);
  EXPECT_LT(s_fresh.overshoot, 0.22);
  // (b): bounded by the unclamped step's overshoot, and settles
  EXPECT_LT(s_limited.overshoot, s_fresh.overshoot);
  EXPECT_LT(s_limited.overshoot, 0.05);
  EXPECT_NEAR(limited.back(), 20.0, 0.3);
}

// No RPDO3 ever: bit-identical to a run that receives RPDO3 frames the amplifier ignores
// (rated torque 0) and to one with a budget of no offset and limits beyond the current
// limit. The scenario goes through csv steps, a load, a reversal at the current limit, a
// quick stop and csp.
TEST(ForceBudget, NoRpdo3IsTodaysBehaviour) {
  enum Variant { kNone, kIgnored, kNeutral };
  auto trace = [](Variant v) {
    SimAmplifier a(1);
    a.motor.params().load_torque_Nm = 0.01;
    if (v == kIgnored) a.config.rated_torque_mNm = 0;
    EXPECT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    std::vector<double> out;
    auto cycle = [&](uint16_t cw, int32_t vel, int8_t mode, int32_t pos) {
      a.rpdo1(cw, vel, mode);
      if (mode == KIWI_CO_MODE_CSP) a.rpdo2(pos, 0);
      if (v == kIgnored) a.rpdo3(500, 10, 10);
      if (v == kNeutral) a.rpdo3(0, 65535, 65535);
      a.run_control_ticks(1);
      out.push_back(kiwi_servo_current_reference_A(&a.servo));
      out.push_back(a.motor.omega_rad_s);
    };
    for (int k = 0; k < 200; ++k) cycle(KIWI_CW_CMD_ENABLE_OPERATION, 20000, KIWI_CO_MODE_CSV, 0);
    for (int k = 0; k < 200; ++k) cycle(KIWI_CW_CMD_ENABLE_OPERATION, -400000, KIWI_CO_MODE_CSV, 0);
    for (int k = 0; k < 200; ++k) cycle(KIWI_CW_CMD_QUICK_STOP, 0, KIWI_CO_MODE_CSV, 0);
    for (int k = 0; k < 100; ++k) cycle(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSV, 0);
    const int32_t start = kiwi_servo_position_inc(&a.servo);
    for (int k = 0; k < 300; ++k) cycle(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSP, start + 5 * k);
    EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), 0u);
    return out;
  };
  const std::vector<double> none = trace(kNone), ignored = trace(kIgnored), neutral = trace(kNeutral);
  ASSERT_EQ(none.size(), ignored.size());
  ASSERT_EQ(none.size(), neutral.size());
  size_t differ_ignored = 0, differ_neutral = 0;
  for (size_t k = 0; k < none.size(); ++k) {
    differ_ignored += none[k] != ignored[k];
    differ_neutral += none[k] != neutral[k];
  }
  EXPECT_EQ(differ_ignored, 0u);
  EXPECT_EQ(differ_neutral, 0u);
  // the reversal reached the symmetric limit, so the comparison covered the clamp
  double most_negative = 0;
  for (size_t k = 0; k < none.size(); k += 2) most_negative = std::min(most_negative, none[k]);
  EXPECT_EQ(most_negative, -5.0);
}

// RPDO3 does not feed the watchdog: RPDO3 alone trips it after rpdo_timeout_ms.
TEST(ForceBudget, DoesNotFeedTheWatchdog) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  a.stream(0.02, KIWI_CW_CMD_ENABLE_OPERATION, 0);
  int ticks = 0;
  for (; ticks < 200 && kiwi_servo_fault_bits(&a.servo) == 0; ++ticks) {
    a.rpdo3(0, 1000, 1000);
    a.run_control_ticks(1);
  }
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_CAN_TIMEOUT);
  EXPECT_NEAR(ticks, 101, 1);
}

// Frames stop while the budget clamps an acceleration: the budget holds until the watchdog
// trips; the watchdog's fault reaction then brakes with the configured 5 A although the
// budget's negative limit was 0.
TEST(ForceBudget, HeldUntilWatchdogThenReactionBrakes) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  stream_budget(a, 0.05, 300000, 0, 300, 0);  // +1.5 A, never negative: 1500 rad/s^2
  ASSERT_TRUE(a.servo.torque_budget_held);
  EXPECT_NEAR(a.motor.omega_rad_s, 73.0, 3.0);
  const float held_A = static_cast<float>(300 * a.servo.current_per_permille_A);
  int ticks = 0;
  for (; kiwi_servo_fault_bits(&a.servo) == 0 && ticks < 200; ++ticks) {
    a.run_control_ticks(1);
    if (kiwi_servo_fault_bits(&a.servo) == 0) {
      ASSERT_TRUE(a.servo.torque_budget_held) << ticks;
      ASSERT_EQ(demand(a), held_A) << ticks;  // still accelerating at the budget
    }
  }
  EXPECT_NEAR(ticks, 101, 1);
  ASSERT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_CAN_TIMEOUT);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  EXPECT_FALSE(a.servo.torque_budget_held);
  EXPECT_GT(a.motor.omega_rad_s, 200.0);
  // The ramp starts from the reference (the 300 rad/s target) at 2000 rad/s^2, which needs
  // 2 A of braking current: standstill after 150 ms plus the lag. With the budget's negative
  // limit of 0 the wheel would coast on.
  const double reference_at_trip = a.servo.velocity_reference_rad_s;
  EXPECT_NEAR(reference_at_trip, 300.0, 2.0);
  float most_negative = 0;
  int stop_ticks = 0;
  for (; stop_ticks < 400 && std::fabs(a.motor.omega_rad_s) > 1.0; ++stop_ticks) {
    a.run_control_ticks(1);
    most_negative = std::min(most_negative, demand(a));
    ASSERT_GE(demand(a), -a.config.current_limit_A);
  }
  EXPECT_LT(most_negative, -1.9f);
  EXPECT_LT(stop_ticks, reference_at_trip / 2000.0 * 1000 + 20);
}

// Quick stop: the ramp brakes with the configured limit; RPDO3 frames that keep coming are
// not taken up, and after the return to Operation enabled the next one is.
TEST(ForceBudget, QuickStopBrakesDespiteZeroNegativeLimit) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  stream_budget(a, 0.3, 50000, 0, 1000, 1000);
  stream_budget(a, 0.01, 50000, 0, 1000, 0);  // the plan: no braking force on this wheel
  ASSERT_NEAR(a.motor.omega_rad_s, 50.0, 1.0);
  ASSERT_TRUE(a.servo.torque_budget_held);
  std::vector<float> d;
  stream_budget(a, 0.03, 50000, 0, 1000, 0, &d, KIWI_CW_CMD_QUICK_STOP);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_QUICK_STOP_ACTIVE);
  EXPECT_FALSE(a.servo.torque_budget_held);
  EXPECT_LT(*std::min_element(d.begin(), d.end()), -1.9f);  // 2000 rad/s^2 = 2 A
  EXPECT_LT(a.motor.omega_rad_s, 10.0);                     // 25 ms ramp + lag
  stream_budget(a, 0.2, 50000, 0, 1000, 0, &d, KIWI_CW_CMD_QUICK_STOP);
  EXPECT_NEAR(a.motor.omega_rad_s, 0.0, 0.5);
  stream_budget(a, 0.002, 0, 0, 100, 100);  // back: enable operation, then RPDO3
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED);
  EXPECT_TRUE(a.servo.torque_budget_held);
  EXPECT_NEAR(a.servo.positive_current_limit_A, 0.5f, 1e-5);
}

// Following error in csp: the fault reaction's ramp brakes with the configured limit too.
TEST(ForceBudget, FaultReactionBrakesDespiteZeroNegativeLimit) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable(KIWI_CO_MODE_CSP);
  const double inc_per_tick = 30.0 / (2 * M_PI) * 4096 / 1000.0;  // 30 rad/s
  int k = 1;
  for (; k <= 300; ++k) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSP);
    a.rpdo2(static_cast<int32_t>(std::lround(inc_per_tick * k)), 30000);
    a.rpdo3(0, 1000, k > 290 ? 0 : 1000);  // the last 10 ms: no braking force planned
    a.run_control_ticks(1);
  }
  ASSERT_NEAR(a.motor.omega_rad_s, 30.0, 1.0);
  ASSERT_TRUE(a.servo.torque_budget_held);
  // a target jump beyond the following-error limit
  a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, KIWI_CO_MODE_CSP);
  a.rpdo2(static_cast<int32_t>(std::lround(inc_per_tick * k)) + 10000, 30000);
  a.rpdo3(0, 1000, 0);
  a.run_control_ticks(1);
  ASSERT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_FOLLOWING_ERROR);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  EXPECT_FALSE(a.servo.torque_budget_held);
  float most_negative = 0;
  for (int t = 0; t < 150; ++t) {  // 15 ms ramp, then the hold
    a.rpdo3(0, 1000, 0);  // ignored outside Operation enabled
    a.run_control_ticks(1);
    most_negative = std::min(most_negative, demand(a));
    if (t == 25) {
      EXPECT_LT(a.motor.omega_rad_s, 5.0);
    }
  }
  EXPECT_FALSE(a.servo.torque_budget_held);
  EXPECT_LT(most_negative, -1.9f);
  EXPECT_NEAR(a.motor.omega_rad_s, 0.0, 0.5);
}

// An encoder fault: the ramp runs on the back-EMF estimate, whose error would drive the
// current to its limit. Its clamp is +-the larger limit of the budget held at the fault
// (1.5 A here, not the configured 5 A): the ramp's 2000 rad/s^2 needs 2 A, so it brakes at
// 1.5 A. The offset is dropped, RPDO3 frames that keep coming are not taken up.
TEST(ForceBudget, EncoderFaultRampKeepsTheBudgetsMagnitude) {
  SimAmplifier a(1);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  stream_budget(a, 0.3, 200000, 0, 300, 200);  // 200 rad/s, +1.5 A / -1.0 A
  ASSERT_TRUE(a.servo.torque_budget_held);
  ASSERT_NEAR(a.motor.omega_rad_s, 200.0, 3.0);
  a.encoder_ok = false;
  std::vector<float> d;
  stream_budget(a, 0.05, 200000, 0, 300, 200, &d);  // the master's frames keep coming
  ASSERT_EQ(kiwi_servo_fault_bits(&a.servo), KIWI_FAULT_ENCODER);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_FAULT_REACTION_ACTIVE);
  EXPECT_FALSE(a.servo.torque_budget_held);
  EXPECT_NEAR(a.servo.reaction_current_limit_A, 1.5f, 1e-5);
  EXPECT_GE(*std::min_element(d.begin(), d.end()), -1.5f - 1e-5f);
  EXPECT_LE(*std::max_element(d.begin(), d.end()), 1.5f + 1e-5f);
  EXPECT_LT(*std::min_element(d.begin(), d.end()), -1.49f);  // it brakes, at the budget's magnitude
  EXPECT_LT(a.motor.omega_rad_s, 200.0 - 1500.0 * 0.05 + 15.0);
  // Standstill, the reaction ends, and after the reset the next reaction starts afresh.
  stream_budget(a, 0.5, 200000, 0, 300, 200);
  EXPECT_LT(std::fabs(a.motor.omega_rad_s), 3.0);
  // Without a held budget (none sent) the ramp has the configured limit.
  SimAmplifier b(1);
  ASSERT_EQ(b.init(), KIWI_SERVO_OK);
  b.enable();
  b.stream(0.3, KIWI_CW_CMD_ENABLE_OPERATION, 200000);
  b.encoder_ok = false;
  b.run_control_ticks(1);
  ASSERT_EQ(kiwi_servo_fault_bits(&b.servo), KIWI_FAULT_ENCODER);
  EXPECT_EQ(b.servo.reaction_current_limit_A, 0.0f);
  float most_negative = 0.0f;
  for (int t = 0; t < 50; ++t) {
    b.run_control_ticks(1);
    most_negative = std::min(most_negative, demand(b));
  }
  EXPECT_LT(most_negative, -1.9f);
}

// Every way out of Operation enabled drops the budget; back in Operation enabled without a
// new RPDO3 the loop has today's symmetric 5 A again.
TEST(ForceBudget, ClearedWhenLeavingOperationEnabled) {
  DcMotorParams locked;
  locked.rotor_locked = true;
  enum Exit { kDisableOperation, kShutdown, kDisableVoltage, kQuickStop, kNmtStop, kNmtPreOp, kResetNode, kFault };
  for (int e = kDisableOperation; e <= kFault; ++e) {
    SimAmplifier a(1, locked);
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    stream_budget(a, 0.01, 0, 100, 200, 200);
    ASSERT_TRUE(a.servo.torque_budget_held) << e;
    EXPECT_NEAR(a.servo.torque_offset_A, 0.5f, 1e-5) << e;
    switch (e) {
      case kDisableOperation: a.rpdo1(KIWI_CW_CMD_DISABLE_OPERATION); break;
      case kShutdown: a.rpdo1(KIWI_CW_CMD_SHUTDOWN); break;
      case kDisableVoltage: a.rpdo1(KIWI_CW_CMD_DISABLE_VOLTAGE); break;
      case kQuickStop: a.rpdo1(KIWI_CW_CMD_QUICK_STOP); break;
      case kNmtStop: a.nmt(KIWI_CO_NMT_STOP, 1); break;
      case kNmtPreOp: a.nmt(KIWI_CO_NMT_ENTER_PRE_OPERATIONAL, 1); break;
      case kResetNode: a.nmt(KIWI_CO_NMT_RESET_NODE, 1); break;
      case kFault: a.encoder_ok = false; a.run_control_ticks(1); a.encoder_ok = true; break;
    }
    EXPECT_NE(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED) << e;
    EXPECT_FALSE(a.servo.torque_budget_held) << e;
    EXPECT_EQ(a.servo.torque_offset_A, 0.0f) << e;
    EXPECT_EQ(a.servo.positive_current_limit_A, a.config.current_limit_A) << e;
    EXPECT_EQ(a.servo.negative_current_limit_A, a.config.current_limit_A) << e;
    if (e == kFault) {
      a.run_control_ticks(400);  // reaction done
      a.rpdo1(KIWI_CW_CMD_FAULT_RESET);
      ASSERT_EQ(kiwi_servo_fault_bits(&a.servo), 0u);
    }
    a.enable();
    ASSERT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED) << e;
    a.stream(0.2, KIWI_CW_CMD_ENABLE_OPERATION, 500000);  // no RPDO3
    EXPECT_EQ(demand(a), a.config.current_limit_A) << e;
  }
  // An RPDO3 before Operation enabled is not taken up either.
  SimAmplifier b(1, locked);
  ASSERT_EQ(b.init(), KIWI_SERVO_OK);
  b.nmt(KIWI_CO_NMT_START, 1);
  b.rpdo1(KIWI_CW_CMD_SHUTDOWN);
  b.rpdo1(KIWI_CW_CMD_SWITCH_ON);
  b.rpdo3(0, 100, 100);
  b.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION);
  EXPECT_FALSE(b.servo.torque_budget_held);
  b.stream(0.2, KIWI_CW_CMD_ENABLE_OPERATION, 500000);
  EXPECT_EQ(demand(b), b.config.current_limit_A);
}

// RPDO3 is ignored with rated_torque_mNm = 0 (counted), outside NMT Operational (not even
// counted: PDOs do not exist there) and with a wrong DLC.
TEST(ForceBudget, IgnoredWithoutRatedTorqueInPreOperationalAndWithWrongDlc) {
  DcMotorParams locked;
  locked.rotor_locked = true;
  {
    SimAmplifier a(1, locked);
    a.config.rated_torque_mNm = 0;
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    stream_budget(a, 0.2, 500000, 100, 200, 200);
    EXPECT_FALSE(a.servo.torque_budget_held);
    EXPECT_EQ(a.servo.rpdo3_ignored, 200u);
    EXPECT_EQ(demand(a), a.config.current_limit_A);
  }
  {
    SimAmplifier a(1, locked);
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.rpdo3(0, 100, 100);  // Pre-operational
    EXPECT_EQ(a.servo.rpdo3_ignored, 0u);
    a.enable();
    a.nmt(KIWI_CO_NMT_ENTER_PRE_OPERATIONAL, 1);
    a.rpdo3(0, 100, 100);
    EXPECT_FALSE(a.servo.torque_budget_held);
  }
  {
    SimAmplifier a(1, locked);
    ASSERT_EQ(a.init(), KIWI_SERVO_OK);
    a.enable();
    kiwi_co_rpdo3_t p{100, 100, 100};
    kiwi_can_frame_t f;
    ASSERT_EQ(kiwi_co_rpdo3_encode(&f, 1, &p), KIWI_CO_OK);
    for (uint8_t dlc : {5, 7, 8}) {
      f.dlc = dlc;
      a.receive(f);
      EXPECT_FALSE(a.servo.torque_budget_held) << int(dlc);
    }
    f.dlc = KIWI_CO_RPDO3_DLC;
    f.id = 0x402;  // another amplifier's
    a.receive(f);
    EXPECT_FALSE(a.servo.torque_budget_held);
    f.id = 0x401;
    a.receive(f);
    EXPECT_TRUE(a.servo.torque_budget_held);
  }
}

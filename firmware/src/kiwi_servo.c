/* Brushed-DC servo amplifier: CANopen NMT + CiA 402 drive, faults, loops.
 * See include/kiwi_servo/kiwi_servo.h and firmware/README.md. */
#include "kiwi_servo/kiwi_servo.h"

#include <stddef.h>

#define KIWI_TWO_PI_F 6.28318530718f

/* Bus-voltage low-pass for faults and telemetry: long enough to ignore PWM
 * ripple, short enough to trip within a few control periods. */
#define KIWI_BUS_FILTER_TAU_S 0.001f

/* The current loop divides by the bus voltage; never by less than this. */
#define KIWI_MIN_COMPENSATION_BUS_V 1.0f
/* Back-EMF speed low-pass: it smooths the PWM-rate samples; with the L*dI/dt term in the
 * estimate it can stay short against the velocity loop (its lag is decel * tau). */
#define KIWI_EMF_FILTER_TAU_S 0.002f

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }
static float absf(float x) { return x < 0.0f ? -x : x; }
static float minf(float a, float b) { return a < b ? a : b; }

static uint32_t abs_i32_as_u32(int32_t x) {
  return x < 0 ? (uint32_t)0u - (uint32_t)x : (uint32_t)x;
}

/* ---- Configuration ------------------------------------------------------- */

void kiwi_servo_default_config(kiwi_servo_config_t *c, uint8_t node_id) {
  if (c == NULL) return;
  c->node_id = node_id;
  c->pwm_rate_hz = 20000u;
  c->control_rate_hz = KIWI_SERVO_CONTROL_RATE_DEFAULT_HZ;
  c->heartbeat_period_ms = 100u;
  c->rpdo_timeout_ms = 100u;
  c->tpdo2_sync_divider = 1u;

  /* Reference motor: R = 1.0 ohm, L = 0.2 mH. PI zero on the electrical pole
   * (ki/kp = R/L), closed-loop bandwidth kp/L = 5000 rad/s. */
  c->current_kp_V_per_A = 1.0f;
  c->current_ki_V_per_As = 5000.0f;
  c->current_limit_A = 5.0f;
  c->overcurrent_trip_A = 8.0f;
  c->max_modulation = 0.95f;
  c->bus_voltage_compensation = true;
  c->nominal_bus_voltage_V = 24.0f;
  c->undervoltage_V = 17.0f;
  c->overvoltage_V = 30.0f;
  c->bus_voltage_hysteresis_V = 0.5f;

  c->encoder_counts_per_rev = 4096u;
  c->encoder_max_step_inc = 1500u; /* 2300 rad/s at 1 kHz, 3x the no-load speed */
  c->velocity_estimator_bandwidth_rad_s = 600.0f;

  /* kphi = 0.03 Nm/A, J = 3e-5 kg m^2: kp * kphi / J = 100 rad/s crossover. */
  c->velocity_gains.type = KIWI_SERVO_CTRL_PI;
  c->velocity_gains.kp = 0.1f;  /* A per rad/s */
  c->velocity_gains.ki = 2.0f;  /* A per rad */
  c->velocity_gains.kd = 0.0f;  /* A per rad/s^2 */
  c->velocity_ff_A_per_rad_s = 0.0f;
  c->velocity_limit_rad_s = 800.0f;
  c->quick_stop_decel_rad_s2 = 2000.0f;
  c->interpolate_velocity_target = true;

  /* The loop can still stop the motor after these; not after over-current or a bus
   * voltage fault, where the power stage itself is in doubt. */
  c->quick_stop_fault_mask = KIWI_FAULT_ENCODER | KIWI_FAULT_CAN_TIMEOUT | KIWI_FAULT_FOLLOWING_ERROR;
  c->motor_resistance_ohm = 1.0f;
  c->motor_kphi_V_s_per_rad = 0.03f;
  c->motor_inductance_H = 0.2e-3f;
  c->fault_reaction_hold_ms = 200u;
  c->rated_torque_mNm = 150u; /* kphi * current_limit_A: 1000 per mille = the current limit */

  c->position_gains.type = KIWI_SERVO_CTRL_P;
  c->position_gains.kp = 40.0f; /* rad/s per rad */
  c->position_gains.ki = 0.0f;
  c->position_gains.kd = 0.0f;
  c->following_error_limit_inc = 4096u; /* one motor revolution */
}

static bool gains_valid(const kiwi_servo_pid_gains_t *g) {
  return (unsigned)g->type <= (unsigned)KIWI_SERVO_CTRL_PID && g->kp >= 0.0f &&
         g->ki >= 0.0f && g->kd >= 0.0f;
}

static kiwi_servo_status_t validate(const kiwi_servo_config_t *c, const kiwi_servo_hal_t *h) {
  if (h->set_pwm_duty == NULL || h->set_bridge_enabled == NULL || h->read_current_A == NULL ||
      h->read_bus_voltage_V == NULL || h->read_encoder == NULL || h->can_transmit == NULL ||
      h->set_fault_line == NULL || h->now_us == NULL)
    return KIWI_SERVO_ERR_HAL;
  if (!kiwi_co_node_id_valid(c->node_id)) return KIWI_SERVO_ERR_NODE_ID;
  if (c->control_rate_hz < KIWI_SERVO_CONTROL_RATE_MIN_HZ ||
      c->control_rate_hz > KIWI_SERVO_CONTROL_RATE_MAX_HZ)
    return KIWI_SERVO_ERR_CONTROL_RATE;
  /* the current loop must be clearly faster than the outer loop */
  if (c->pwm_rate_hz < 4u * c->control_rate_hz || c->pwm_rate_hz > KIWI_SERVO_PWM_RATE_MAX_HZ)
    return KIWI_SERVO_ERR_PWM_RATE;
  if (c->tpdo2_sync_divider < 1u || c->tpdo2_sync_divider > 240u) return KIWI_SERVO_ERR_CONFIG;
  if (!(c->current_kp_V_per_A >= 0.0f) || !(c->current_ki_V_per_As >= 0.0f) ||
      !(c->current_limit_A > 0.0f) || !(c->overcurrent_trip_A > c->current_limit_A) ||
      !(c->max_modulation > 0.0f && c->max_modulation <= 1.0f) ||
      !(c->nominal_bus_voltage_V > 0.0f) || !(c->undervoltage_V >= 0.0f) ||
      !(c->overvoltage_V > c->undervoltage_V + 2.0f * c->bus_voltage_hysteresis_V) ||
      !(c->bus_voltage_hysteresis_V >= 0.0f))
    return KIWI_SERVO_ERR_CONFIG;
  if (c->encoder_counts_per_rev == 0u || c->encoder_max_step_inc == 0u ||
      c->encoder_max_step_inc > 0x7FFFFFFFu ||
      !(c->velocity_estimator_bandwidth_rad_s > 0.0f) ||
      /* the discrete tracking estimator is stable for bandwidth * dt < 1 */
      !(c->velocity_estimator_bandwidth_rad_s < (float)c->control_rate_hz))
    return KIWI_SERVO_ERR_CONFIG;
  if (!gains_valid(&c->velocity_gains) || !gains_valid(&c->position_gains) ||
      !(c->velocity_ff_A_per_rad_s >= 0.0f) || !(c->velocity_limit_rad_s > 0.0f) ||
      !(c->quick_stop_decel_rad_s2 > 0.0f) || c->following_error_limit_inc == 0u ||
      c->following_error_limit_inc > 0x7FFFFFFFu)
    return KIWI_SERVO_ERR_CONFIG;
  /* over-current opens the bridge in the PWM tick, before any reaction could run */
  if ((c->quick_stop_fault_mask & ~KIWI_FAULT_ALL) != 0u ||
      (c->quick_stop_fault_mask & KIWI_FAULT_OVERCURRENT) != 0u ||
      !(c->motor_resistance_ohm >= 0.0f) || !(c->motor_kphi_V_s_per_rad >= 0.0f) ||
      !(c->motor_inductance_H >= 0.0f) ||
      c->fault_reaction_hold_ms > 60000u)
    return KIWI_SERVO_ERR_CONFIG;
  /* torque to current needs kphi; a kphi so small the rated current overflows is no motor */
  if (c->rated_torque_mNm != 0u &&
      !(c->motor_kphi_V_s_per_rad > 0.0f && (float)c->rated_torque_mNm * 1e-3f / c->motor_kphi_V_s_per_rad < 1e30f))
    return KIWI_SERVO_ERR_CONFIG;
  return KIWI_SERVO_OK;
}

/* ---- Small helpers ------------------------------------------------------- */

static uint32_t now_us(const kiwi_servo_t *ctx) { return ctx->hal.now_us(ctx->hal.user); }

/* The speed the loops act on and TPDO1 reports: the encoder's, or the back-EMF's once the
 * encoder failed. */
static float measured_velocity_rad_s(const kiwi_servo_t *ctx) {
  return (ctx->fault_bits & KIWI_FAULT_ENCODER) ? ctx->emf_velocity_rad_s : ctx->velocity_estimate_rad_s;
}

static void transmit(kiwi_servo_t *ctx, const kiwi_can_frame_t *f) {
  if (!ctx->hal.can_transmit(ctx->hal.user, f)) ctx->tx_dropped++;
}

static void send_heartbeat(kiwi_servo_t *ctx, uint8_t state) {
  kiwi_can_frame_t f;
  if (kiwi_co_heartbeat_encode(&f, ctx->config.node_id, state) == KIWI_CO_OK) transmit(ctx, &f);
}

static void send_emcy(kiwi_servo_t *ctx, uint16_t code) {
  kiwi_can_frame_t f;
  kiwi_co_emcy_t e;
  /* CiA 301: no EMCY in NMT Stopped; the fault stays latched and visible */
  if (ctx->nmt_state == KIWI_CO_NMT_STATE_STOPPED) return;
  e.error_code = code;
  e.error_register = kiwi_servo_error_register(ctx->fault_bits);
  e.fault_bits = ctx->fault_bits;
  if (kiwi_co_emcy_encode(&f, ctx->config.node_id, &e) == KIWI_CO_OK) transmit(ctx, &f);
}

static float counts_to_rad(const kiwi_servo_t *ctx, int32_t counts) {
  return (float)counts * (KIWI_TWO_PI_F / (float)ctx->config.encoder_counts_per_rev);
}

static int32_t position_error_inc(const kiwi_servo_t *ctx) {
  /* wrap-safe difference of two's-complement positions */
  return kiwi_co_u32_to_i32((uint32_t)ctx->target_position_inc - ctx->position_inc);
}

static void pid_reset(kiwi_servo_pid_state_t *s, float measurement) {
  s->integral = 0.0f;
  s->previous_measurement = measurement;
}

/* One step of a P/PI/PD/PID with derivative on the measurement (no kick on
 * reference steps) and conditional integration against the output range [lo, hi]
 * (lo <= 0 <= hi). The integrator stays within [lo, hi] minus the offset: the offset
 * shifts the operating point, the integral corrects only the residual. With offset 0
 * and lo = -hi this is the symmetric clamp bit for bit. */
static float pid_step(kiwi_servo_pid_state_t *s, const kiwi_servo_pid_gains_t *g, float error,
                      float measurement, float feed_forward, float offset, float lo, float hi,
                      float dt, bool *saturated) {
  const bool use_i = g->type == KIWI_SERVO_CTRL_PI || g->type == KIWI_SERVO_CTRL_PID;
  const bool use_d = g->type == KIWI_SERVO_CTRL_PD || g->type == KIWI_SERVO_CTRL_PID;
  float derivative = use_d ? -g->kd * (measurement - s->previous_measurement) / dt : 0.0f;
  float unsaturated = g->kp * error + (use_i ? s->integral : 0.0f) + derivative + feed_forward + offset;
  s->previous_measurement = measurement;
  if (use_i) {
    /* integrate only when that does not push further into the limit; a range that shrank
     * (a new budget) pulls the integral in at once */
    const bool winding_up = (unsaturated > hi && error > 0.0f) || (unsaturated < lo && error < 0.0f);
    s->integral = clampf(s->integral + (winding_up ? 0.0f : g->ki * error * dt), lo - offset, hi - offset);
    unsaturated = g->kp * error + s->integral + derivative + feed_forward + offset;
  } else {
    s->integral = 0.0f;
  }
  *saturated = unsaturated > hi || unsaturated < lo;
  return clampf(unsaturated, lo, hi);
}

/* The budget belongs to the node's plan: it is dropped whenever the drive state changes
 * (the first RPDO3 in Operation enabled takes it up again). */
static void drop_torque_budget(kiwi_servo_t *ctx) {
  ctx->torque_budget_held = false;
  ctx->torque_offset_A = 0.0f;
  ctx->positive_current_limit_A = ctx->config.current_limit_A;
  ctx->negative_current_limit_A = ctx->config.current_limit_A;
}

/* ---- Power stage ---------------------------------------------------------- */

static void power_off(kiwi_servo_t *ctx) {
  ctx->power_enabled = false;
  ctx->current_reference_A = 0.0f;
  ctx->hal.set_pwm_duty(ctx->hal.user, 0.5f, 0.5f);
  ctx->hal.set_bridge_enabled(ctx->hal.user, false);
}

static void power_on(kiwi_servo_t *ctx) {
  ctx->current_reference_A = 0.0f;
  ctx->hal.set_pwm_duty(ctx->hal.user, 0.5f, 0.5f);
  ctx->hal.set_bridge_enabled(ctx->hal.user, true);
  ctx->power_enabled = true;
}

static bool state_drives_motor(kiwi_co402_state_t s) {
  return s == KIWI_CO402_OPERATION_ENABLED || s == KIWI_CO402_QUICK_STOP_ACTIVE;
}

static void set_drive_state(kiwi_servo_t *ctx, kiwi_co402_state_t next) {
  const kiwi_co402_state_t prev = ctx->drive_state;
  if (next == prev) return;
  ctx->drive_state = next;
  drop_torque_budget(ctx);
  if (state_drives_motor(next) && ctx->fault_bits == 0u && !ctx->overcurrent_tripped) {
    if (!state_drives_motor(prev)) {
      /* bumpless start: hold the present position, loops from zero */
      ctx->target_position_inc = kiwi_co_u32_to_i32(ctx->position_inc);
      ctx->velocity_offset_rad_s = 0.0f;
      ctx->velocity_reference_rad_s = 0.0f;
      pid_reset(&ctx->velocity_pid, ctx->velocity_estimate_rad_s);
      pid_reset(&ctx->position_pid, 0.0f);
      ctx->last_rpdo_us = now_us(ctx); /* the watchdog starts now */
      power_on(ctx);
    }
  } else {
    power_off(ctx);
  }
}

/* ---- Faults --------------------------------------------------------------- */

uint16_t kiwi_servo_emcy_code(uint16_t fault_bit) {
  switch (fault_bit) {
    case KIWI_FAULT_OVERCURRENT: return KIWI_CO_EMCY_OVERCURRENT;
    case KIWI_FAULT_FOLLOWING_ERROR: return KIWI_CO_EMCY_FOLLOWING_ERROR;
    case KIWI_FAULT_ENCODER: return KIWI_CO_EMCY_ENCODER;
    case KIWI_FAULT_CAN_TIMEOUT: return KIWI_CO_EMCY_RPDO_TIMEOUT;
    case KIWI_FAULT_UNDERVOLTAGE: return KIWI_CO_EMCY_UNDERVOLTAGE;
    case KIWI_FAULT_OVERVOLTAGE: return KIWI_CO_EMCY_OVERVOLTAGE;
    default: return KIWI_CO_EMCY_NO_ERROR;
  }
}

uint8_t kiwi_servo_error_register(uint16_t fault_bits) {
  uint8_t reg = 0u;
  if (fault_bits & KIWI_FAULT_OVERCURRENT) reg |= KIWI_CO_ERR_REG_CURRENT;
  if (fault_bits & (KIWI_FAULT_UNDERVOLTAGE | KIWI_FAULT_OVERVOLTAGE)) reg |= KIWI_CO_ERR_REG_VOLTAGE;
  if (fault_bits & KIWI_FAULT_CAN_TIMEOUT) reg |= KIWI_CO_ERR_REG_COMMUNICATION;
  if (fault_bits & (KIWI_FAULT_FOLLOWING_ERROR | KIWI_FAULT_ENCODER)) reg |= KIWI_CO_ERR_REG_PROFILE;
  if (reg != 0u) reg |= KIWI_CO_ERR_REG_GENERIC;
  return reg;
}

static bool emf_estimate_available(const kiwi_servo_t *ctx) {
  return ctx->config.motor_resistance_ohm > 0.0f && ctx->config.motor_kphi_V_s_per_rad > 0.0f;
}

/* Can the loop still bring the motor to standstill after this fault? */
static bool fault_allows_ramp(const kiwi_servo_t *ctx, uint16_t bit) {
  if ((ctx->config.quick_stop_fault_mask & bit) == 0u) return false;
  return bit != KIWI_FAULT_ENCODER || emf_estimate_available(ctx);
}

/* Transition 13 (-> Fault reaction active). The reaction is the quick-stop ramp while the
 * power stage drives and every latched fault allows it; otherwise the bridge opens now. */
static void latch_fault(kiwi_servo_t *ctx, uint16_t bit) {
  const bool ramping = ctx->drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE && ctx->power_enabled;
  const bool may_ramp = ctx->power_enabled && fault_allows_ramp(ctx, bit) &&
                        (ramping || state_drives_motor(ctx->drive_state));
  if (ctx->fault_bits & bit) return;
  ctx->fault_bits = (uint16_t)(ctx->fault_bits | bit);
  drop_torque_budget(ctx);
  ctx->hal.set_fault_line(ctx->hal.user, true);
  if (!may_ramp) {
    power_off(ctx);
  } else if (!ramping) {
    ctx->reaction_hold_ticks = 0u;
  }
  if (ctx->drive_state != KIWI_CO402_FAULT) ctx->drive_state = KIWI_CO402_FAULT_REACTION_ACTIVE;
  send_emcy(ctx, kiwi_servo_emcy_code(bit));
}

static bool fault_cause_present(const kiwi_servo_t *ctx, uint16_t bit) {
  const kiwi_servo_config_t *c = &ctx->config;
  switch (bit) {
    case KIWI_FAULT_OVERCURRENT: return absf(ctx->current_measured_A) >= c->overcurrent_trip_A;
    case KIWI_FAULT_FOLLOWING_ERROR:
      return ctx->mode_of_operation == KIWI_CO_MODE_CSP &&
             abs_i32_as_u32(position_error_inc(ctx)) > c->following_error_limit_inc;
    case KIWI_FAULT_ENCODER: return ctx->encoder_cause_present;
    case KIWI_FAULT_CAN_TIMEOUT: return !ctx->rpdo_link_alive;
    case KIWI_FAULT_UNDERVOLTAGE:
      return ctx->bus_voltage_filtered_V < c->undervoltage_V + c->bus_voltage_hysteresis_V;
    case KIWI_FAULT_OVERVOLTAGE:
      return ctx->bus_voltage_filtered_V > c->overvoltage_V - c->bus_voltage_hysteresis_V;
    default: return false;
  }
}

/* CiA 402 transition 15: clear every fault whose cause is gone; leave Fault
 * only when none is left. */
static void fault_reset(kiwi_servo_t *ctx) {
  uint16_t bit;
  for (bit = 1u; bit <= KIWI_FAULT_ALL; bit = (uint16_t)(bit << 1)) {
    if ((ctx->fault_bits & bit) && !fault_cause_present(ctx, bit)) {
      if (bit == KIWI_FAULT_OVERCURRENT) ctx->overcurrent_tripped = false;
      ctx->fault_bits = (uint16_t)(ctx->fault_bits & ~bit);
    }
  }
  if (ctx->fault_bits == 0u) {
    ctx->hal.set_fault_line(ctx->hal.user, false);
    set_drive_state(ctx, KIWI_CO402_SWITCH_ON_DISABLED);
    send_emcy(ctx, KIWI_CO_EMCY_NO_ERROR);
  }
}

/* ---- Init and NMT --------------------------------------------------------- */

/* Application part of a reset: drive off, references and position cleared.
 * Latched faults survive: only the CiA 402 fault reset clears them. */
static void reset_application(kiwi_servo_t *ctx) {
  uint32_t counts = 0u;
  power_off(ctx);
  ctx->drive_state =
      ctx->fault_bits ? KIWI_CO402_FAULT : KIWI_CO402_SWITCH_ON_DISABLED; /* transitions 0+1 */
  ctx->last_controlword = 0u;
  ctx->mode_of_operation = KIWI_CO_MODE_CSV;
  ctx->target_velocity_rad_s = 0.0f;
  ctx->target_start_rad_s = 0.0f;
  ctx->target_received_us = now_us(ctx);
  ctx->target_period_s = 0.0f;
  ctx->target_ticks = 0u;
  ctx->target_position_inc = 0;
  ctx->velocity_offset_rad_s = 0.0f;
  ctx->velocity_reference_rad_s = 0.0f;
  ctx->encoder_cause_present = !ctx->hal.read_encoder(ctx->hal.user, &counts);
  ctx->encoder_last_counts = counts;
  ctx->position_inc = 0u;
  ctx->estimator_offset_rad = 0.0f;
  ctx->velocity_estimate_rad_s = 0.0f;
  ctx->emf_velocity_rad_s = 0.0f;
  ctx->emf_previous_current_A = 0.0f;
  ctx->reaction_hold_ticks = 0u;
  pid_reset(&ctx->velocity_pid, 0.0f);
  pid_reset(&ctx->position_pid, 0.0f);
  ctx->current_integral_V = 0.0f;
  ctx->motor_voltage_command_V = 0.0f;
  ctx->current_limit_active = false;
  drop_torque_budget(ctx);
  ctx->hal.set_fault_line(ctx->hal.user, ctx->fault_bits != 0u);
}

static void reset_communication(kiwi_servo_t *ctx) {
  ctx->sync_count = 0u;
  ctx->rpdo_link_alive = false;
  ctx->last_rpdo_us = now_us(ctx);
  send_heartbeat(ctx, KIWI_CO_NMT_STATE_BOOTUP);
  ctx->last_heartbeat_us = now_us(ctx);
  ctx->nmt_state = KIWI_CO_NMT_STATE_PRE_OPERATIONAL; /* automatic after boot-up */
}

kiwi_servo_status_t kiwi_servo_init(kiwi_servo_t *ctx, const kiwi_servo_config_t *config,
                                    const kiwi_servo_hal_t *hal) {
  kiwi_servo_status_t rc;
  if (ctx == NULL) return KIWI_SERVO_ERR_NULL;
  ctx->initialised = false;
  if (config == NULL || hal == NULL) return KIWI_SERVO_ERR_NULL;
  rc = validate(config, hal);
  if (rc != KIWI_SERVO_OK) return rc;

  ctx->config = *config;
  ctx->hal = *hal;
  ctx->control_dt_s = 1.0f / (float)config->control_rate_hz;
  ctx->pwm_dt_s = 1.0f / (float)config->pwm_rate_hz;
  ctx->current_per_permille_A = config->rated_torque_mNm == 0u ? 0.0f
      : (float)config->rated_torque_mNm * 1e-6f / config->motor_kphi_V_s_per_rad;
  ctx->tx_dropped = 0u;
  ctx->rpdo3_ignored = 0u;
  ctx->fault_bits = 0u;
  ctx->overcurrent_tripped = false;
  ctx->drive_state = KIWI_CO402_NOT_READY_TO_SWITCH_ON;
  ctx->nmt_state = KIWI_CO_NMT_STATE_BOOTUP;
  ctx->current_measured_A = hal->read_current_A(hal->user);
  ctx->bus_voltage_V = hal->read_bus_voltage_V(hal->user);
  ctx->bus_voltage_filtered_V = ctx->bus_voltage_V;
  reset_application(ctx);
  ctx->initialised = true;
  reset_communication(ctx);
  return KIWI_SERVO_OK;
}

static void leave_operational(kiwi_servo_t *ctx) {
  /* CiA 402 0x6007 option "disable voltage": PDOs stop, so the motor stops */
  if (state_drives_motor(ctx->drive_state) || ctx->drive_state == KIWI_CO402_SWITCHED_ON ||
      ctx->drive_state == KIWI_CO402_READY_TO_SWITCH_ON)
    set_drive_state(ctx, KIWI_CO402_SWITCH_ON_DISABLED);
}

static void handle_nmt(kiwi_servo_t *ctx, const kiwi_co_nmt_t *nmt) {
  const kiwi_co_nmt_state_t next =
      kiwi_co_nmt_next_state((kiwi_co_nmt_state_t)ctx->nmt_state, nmt->command);
  if (nmt->node_id != 0u && nmt->node_id != ctx->config.node_id) return;
  if (next != KIWI_CO_NMT_STATE_OPERATIONAL) leave_operational(ctx);
  if (nmt->command == KIWI_CO_NMT_RESET_NODE) {
    reset_application(ctx);
    reset_communication(ctx);
  } else if (nmt->command == KIWI_CO_NMT_RESET_COMMUNICATION) {
    reset_communication(ctx);
  } else {
    ctx->nmt_state = (uint8_t)next;
  }
}

/* ---- PDOs ----------------------------------------------------------------- */

static void note_rpdo(kiwi_servo_t *ctx) {
  const uint32_t now = now_us(ctx);
  /* "alive" means this and the previous RPDO are within the timeout */
  ctx->rpdo_link_alive = ctx->config.rpdo_timeout_ms == 0u ||
                         (uint32_t)(now - ctx->last_rpdo_us) <= ctx->config.rpdo_timeout_ms * 1000u;
  ctx->last_rpdo_us = now;
}

/* csv interpolation: learn the master's period from successive RPDO1s (0.5..50 ms; a gap
 * outside that range means "unknown" and the next target is taken as a step). */
static void note_target(kiwi_servo_t *ctx, float target_rad_s) {
  const uint32_t now = now_us(ctx);
  const float gap_s = (float)(uint32_t)(now - ctx->target_received_us) * 1e-6f;
  if (gap_s >= 0.0005f && gap_s <= 0.05f)
    ctx->target_period_s = ctx->target_period_s > 0.0f ? 0.8f * ctx->target_period_s + 0.2f * gap_s : gap_s;
  else
    ctx->target_period_s = 0.0f;
  ctx->target_start_rad_s = ctx->velocity_reference_rad_s;
  ctx->target_received_us = now;
  ctx->target_ticks = 0u;
  ctx->target_velocity_rad_s = target_rad_s;
}

static void handle_rpdo1(kiwi_servo_t *ctx, const kiwi_co_rpdo1_t *p) {
  const bool reset_edge = (p->controlword & KIWI_CW_FAULT_RESET) &&
                          !(ctx->last_controlword & KIWI_CW_FAULT_RESET);
  kiwi_co402_command_t cmd;
  note_rpdo(ctx);
  ctx->last_controlword = p->controlword;
  note_target(ctx, (float)p->target_velocity_mrad_s * 0.001f);
  if ((p->mode_of_operation == KIWI_CO_MODE_CSV || p->mode_of_operation == KIWI_CO_MODE_CSP) &&
      p->mode_of_operation != ctx->mode_of_operation) {
    ctx->mode_of_operation = p->mode_of_operation;
    /* bumpless mode change: csp starts by holding the present position */
    ctx->target_position_inc = kiwi_co_u32_to_i32(ctx->position_inc);
    ctx->velocity_offset_rad_s = 0.0f;
    pid_reset(&ctx->position_pid, 0.0f);
  }
  cmd = kiwi_co402_command_from_controlword(p->controlword);
  if (cmd == KIWI_CO402_CMD_FAULT_RESET) {
    if (reset_edge && ctx->drive_state == KIWI_CO402_FAULT) fault_reset(ctx);
    return;
  }
  if (ctx->drive_state == KIWI_CO402_FAULT || ctx->drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE)
    return;
  set_drive_state(ctx, kiwi_co402_next_state(ctx->drive_state, cmd));
}

static void handle_rpdo2(kiwi_servo_t *ctx, const kiwi_co_rpdo2_t *p) {
  note_rpdo(ctx);
  ctx->target_position_inc = p->target_position_inc;
  ctx->velocity_offset_rad_s = (float)p->velocity_offset_mrad_s * 0.001f;
}

/* Held only in Operation enabled: the budget is for the node's plan, which the drive follows
 * only there. Not a watchdog feed: RPDO1 carries the commands the watchdog guards. Limits
 * and offset beyond current_limit_A mean no more than the limit itself. */
static void handle_rpdo3(kiwi_servo_t *ctx, const kiwi_co_rpdo3_t *p) {
  const float limit = ctx->config.current_limit_A;
  const float k = ctx->current_per_permille_A;
  if (ctx->config.rated_torque_mNm == 0u) {
    ctx->rpdo3_ignored++;
    return;
  }
  if (ctx->drive_state != KIWI_CO402_OPERATION_ENABLED) return;
  ctx->torque_offset_A = clampf((float)p->torque_offset_permille * k, -limit, limit);
  ctx->positive_current_limit_A = minf((float)p->positive_torque_limit_permille * k, limit);
  ctx->negative_current_limit_A = minf((float)p->negative_torque_limit_permille * k, limit);
  ctx->torque_budget_held = true;
}

static void handle_sync(kiwi_servo_t *ctx) {
  kiwi_can_frame_t f;
  kiwi_co_tpdo1_t t1;
  t1.position_actual_inc = kiwi_co_u32_to_i32(ctx->position_inc);
  t1.velocity_actual_drad_s = kiwi_co_round_sat_i16(measured_velocity_rad_s(ctx) * 10.0f);
  t1.statusword = kiwi_servo_statusword(ctx);
  if (kiwi_co_tpdo1_encode(&f, ctx->config.node_id, &t1) == KIWI_CO_OK) transmit(ctx, &f);

  ctx->sync_count++;
  if (ctx->sync_count >= ctx->config.tpdo2_sync_divider) {
    kiwi_co_tpdo2_t t2;
    ctx->sync_count = 0u;
    t2.current_actual_mA = kiwi_co_round_sat_i16(ctx->current_measured_A * 1000.0f);
    t2.bus_voltage_mV = kiwi_co_round_sat_u16(ctx->bus_voltage_filtered_V * 1000.0f);
    t2.fault_bits = ctx->fault_bits;
    t2.current_demand_mA = kiwi_co_round_sat_i16(ctx->current_reference_A * 1000.0f);
    if (kiwi_co_tpdo2_encode(&f, ctx->config.node_id, &t2) == KIWI_CO_OK) transmit(ctx, &f);
  }
}

void kiwi_servo_on_can_frame(kiwi_servo_t *ctx, const kiwi_can_frame_t *frame) {
  const uint8_t node = ctx ? ctx->config.node_id : 0u;
  kiwi_co_nmt_t nmt;
  kiwi_co_rpdo1_t rpdo1;
  kiwi_co_rpdo2_t rpdo2;
  kiwi_co_rpdo3_t rpdo3;
  if (ctx == NULL || frame == NULL || !ctx->initialised) return;

  if (kiwi_co_nmt_decode(frame, &nmt) == KIWI_CO_OK) {
    handle_nmt(ctx, &nmt);
    return;
  }
  /* PDOs and SYNC exist only in Operational */
  if (ctx->nmt_state != KIWI_CO_NMT_STATE_OPERATIONAL) return;
  if (kiwi_co_sync_decode(frame, NULL) == KIWI_CO_OK) {
    handle_sync(ctx);
  } else if (kiwi_co_rpdo1_decode(frame, node, &rpdo1) == KIWI_CO_OK) {
    handle_rpdo1(ctx, &rpdo1);
  } else if (kiwi_co_rpdo2_decode(frame, node, &rpdo2) == KIWI_CO_OK) {
    handle_rpdo2(ctx, &rpdo2);
  } else if (kiwi_co_rpdo3_decode(frame, node, &rpdo3) == KIWI_CO_OK) {
    handle_rpdo3(ctx, &rpdo3);
  }
}

/* ---- Current loop (PWM rate) ---------------------------------------------- */

/* Back-EMF speed w = (V - R*I - L*dI/dt) / kphi at the PWM rate: the voltage the bridge
 * applied over the last period, that period's mean current and its change. Without the
 * L*dI/dt term every step of the current reference shows as a speed step (6 V/A of current
 * gain / kphi), which the velocity PI answers with a larger step: a limit cycle. */
static void update_emf_velocity(kiwi_servo_t *ctx, float current_A) {
  const kiwi_servo_config_t *c = &ctx->config;
  const float previous_A = ctx->emf_previous_current_A;
  float raw_rad_s;
  ctx->emf_previous_current_A = current_A;
  if (!emf_estimate_available(ctx)) return;
  if (!ctx->power_enabled || ctx->overcurrent_tripped) {
    ctx->emf_velocity_rad_s = ctx->velocity_estimate_rad_s; /* no voltage to read */
    return;
  }
  raw_rad_s = (ctx->motor_voltage_command_V - c->motor_resistance_ohm * 0.5f * (current_A + previous_A) -
               c->motor_inductance_H * (current_A - previous_A) / ctx->pwm_dt_s) /
              c->motor_kphi_V_s_per_rad;
  ctx->emf_velocity_rad_s +=
      clampf(ctx->pwm_dt_s / KIWI_EMF_FILTER_TAU_S, 0.0f, 1.0f) * (raw_rad_s - ctx->emf_velocity_rad_s);
}

void kiwi_servo_pwm_tick(kiwi_servo_t *ctx) {
  const kiwi_servo_config_t *c;
  float current_A, bus_V, alpha, bus_used_V, voltage_limit_V, error_A, voltage_V, duty_diff;
  if (ctx == NULL || !ctx->initialised) return;
  c = &ctx->config;

  current_A = ctx->hal.read_current_A(ctx->hal.user);
  bus_V = ctx->hal.read_bus_voltage_V(ctx->hal.user);
  ctx->current_measured_A = current_A;
  ctx->bus_voltage_V = bus_V;
  alpha = clampf(ctx->pwm_dt_s / KIWI_BUS_FILTER_TAU_S, 0.0f, 1.0f);
  ctx->bus_voltage_filtered_V += alpha * (bus_V - ctx->bus_voltage_filtered_V);

  /* over-current acts here, within one PWM period; the control tick latches */
  if (!ctx->overcurrent_tripped && absf(current_A) >= c->overcurrent_trip_A) {
    ctx->overcurrent_tripped = true;
    ctx->hal.set_bridge_enabled(ctx->hal.user, false);
  }
  update_emf_velocity(ctx, current_A);
  if (!ctx->power_enabled || ctx->overcurrent_tripped) {
    ctx->current_integral_V = 0.0f;
    ctx->motor_voltage_command_V = 0.0f;
    ctx->hal.set_pwm_duty(ctx->hal.user, 0.5f, 0.5f);
    return;
  }

  /* The bridge multiplies the duty difference by the bus voltage: dividing by
   * the measured bus voltage keeps every loop gain constant with the battery
   * state (thesis 5.3.5.2); without compensation the nominal value is used. */
  bus_used_V = c->bus_voltage_compensation ? bus_V : c->nominal_bus_voltage_V;
  if (bus_used_V < KIWI_MIN_COMPENSATION_BUS_V) bus_used_V = KIWI_MIN_COMPENSATION_BUS_V;
  voltage_limit_V = c->max_modulation * bus_used_V;

  error_A = ctx->current_reference_A - current_A;
  voltage_V = c->current_kp_V_per_A * error_A + ctx->current_integral_V;
  if (!((voltage_V > voltage_limit_V && error_A > 0.0f) ||
        (voltage_V < -voltage_limit_V && error_A < 0.0f))) {
    ctx->current_integral_V = clampf(
        ctx->current_integral_V + c->current_ki_V_per_As * error_A * ctx->pwm_dt_s,
        -voltage_limit_V, voltage_limit_V);
  }
  voltage_V = clampf(c->current_kp_V_per_A * error_A + ctx->current_integral_V, -voltage_limit_V,
                     voltage_limit_V);
  ctx->motor_voltage_command_V = voltage_V;

  duty_diff = voltage_V / bus_used_V;
  ctx->hal.set_pwm_duty(ctx->hal.user, 0.5f + 0.5f * duty_diff, 0.5f - 0.5f * duty_diff);
}

/* ---- Velocity / position loop (control rate) ------------------------------ */

static void update_encoder(kiwi_servo_t *ctx) {
  const kiwi_servo_config_t *c = &ctx->config;
  const float dt = ctx->control_dt_s;
  const float bw = c->velocity_estimator_bandwidth_rad_s;
  uint32_t counts = ctx->encoder_last_counts;
  const bool ok = ctx->hal.read_encoder(ctx->hal.user, &counts);
  const int32_t delta = kiwi_co_u32_to_i32(counts - ctx->encoder_last_counts);
  float error_rad;

  ctx->encoder_last_counts = counts;
  ctx->encoder_cause_present = !ok || abs_i32_as_u32(delta) > c->encoder_max_step_inc;
  /* an impossible jump is not motion: keep it out of position and velocity */
  if (!ctx->encoder_cause_present) ctx->position_inc += (uint32_t)delta;

  /* Second-order tracking estimator (PLL-like) on the measured position,
   * kept relative to the measurement so float precision does not degrade with
   * travelled distance. */
  ctx->estimator_offset_rad += ctx->velocity_estimate_rad_s * dt -
                               (ctx->encoder_cause_present ? 0.0f : counts_to_rad(ctx, delta));
  error_rad = -ctx->estimator_offset_rad;
  ctx->estimator_offset_rad += 2.0f * bw * error_rad * dt;
  ctx->velocity_estimate_rad_s += bw * bw * error_rad * dt;
}

static float ramp_to_zero(float reference, float step) {
  return reference > step ? reference - step : (reference < -step ? reference + step : 0.0f);
}

/* csv: the master's target, ramped over the measured RPDO period when configured. Counted
 * in ticks since the target came, whatever the interrupt's phase: a 1 kHz master to a
 * 1 kHz loop steps as before, a 100 Hz one ramps over ten ticks. */
static float csv_target_reference(kiwi_servo_t *ctx) {
  float elapsed_s, fraction;
  if (!ctx->config.interpolate_velocity_target || !(ctx->target_period_s > 0.0f)) return ctx->target_velocity_rad_s;
  if (ctx->target_ticks < 0xFFFFu) ctx->target_ticks++;
  elapsed_s = (float)ctx->target_ticks * ctx->control_dt_s;
  fraction = elapsed_s >= ctx->target_period_s ? 1.0f : elapsed_s / ctx->target_period_s;
  return ctx->target_start_rad_s + (ctx->target_velocity_rad_s - ctx->target_start_rad_s) * fraction;
}

/* Fault reaction active: the quick-stop ramp, or the master's csv target where that is
 * nearer standstill on the same side (a master that still runs brakes all wheels along
 * one path; the drive never takes a target that stops it later or reverses it). */
static float fault_reaction_reference(kiwi_servo_t *ctx) {
  const float ramped = ramp_to_zero(ctx->velocity_reference_rad_s, ctx->config.quick_stop_decel_rad_s2 * ctx->control_dt_s);
  float target;
  if (ctx->mode_of_operation != KIWI_CO_MODE_CSV || (ctx->fault_bits & KIWI_FAULT_CAN_TIMEOUT)) return ramped;
  target = csv_target_reference(ctx);
  if (ramped >= 0.0f ? (target >= 0.0f && target < ramped) : (target <= 0.0f && target > ramped)) return target;
  return ramped;
}

static void run_loops(kiwi_servo_t *ctx) {
  const kiwi_servo_config_t *c = &ctx->config;
  const float dt = ctx->control_dt_s;
  const float omega = measured_velocity_rad_s(ctx);
  float reference, current_A, lo = -c->current_limit_A, hi = c->current_limit_A, offset = 0.0f;
  bool saturated = false;

  if (ctx->drive_state == KIWI_CO402_QUICK_STOP_ACTIVE) {
    reference = ramp_to_zero(ctx->velocity_reference_rad_s, c->quick_stop_decel_rad_s2 * dt);
  } else if (ctx->drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE) {
    reference = fault_reaction_reference(ctx);
  } else if (ctx->mode_of_operation == KIWI_CO_MODE_CSP) {
    const int32_t error_inc = position_error_inc(ctx);
    bool pos_saturated;
    if (abs_i32_as_u32(error_inc) > c->following_error_limit_inc) {
      latch_fault(ctx, KIWI_FAULT_FOLLOWING_ERROR);
      return;
    }
    /* the "measurement" is minus the error, so D acts on the error: the
     * target moves continuously in csp, and its rate is the wanted damping */
    reference = pid_step(&ctx->position_pid, &c->position_gains, counts_to_rad(ctx, error_inc),
                         -counts_to_rad(ctx, error_inc), ctx->velocity_offset_rad_s, 0.0f,
                         -c->velocity_limit_rad_s, c->velocity_limit_rad_s, dt, &pos_saturated);
  } else {
    reference = csv_target_reference(ctx);
  }
  reference = clampf(reference, -c->velocity_limit_rad_s, c->velocity_limit_rad_s);
  ctx->velocity_reference_rad_s = reference;

  /* The node's force budget only while the drive follows its plan. The stop ramps use the
   * configured limit: quick_stop_decel is commissioned within friction, and a budget with
   * a negative limit of 0 would not let the wheel brake. */
  if (ctx->torque_budget_held && ctx->drive_state == KIWI_CO402_OPERATION_ENABLED) {
    lo = -ctx->negative_current_limit_A;
    hi = ctx->positive_current_limit_A;
    offset = ctx->torque_offset_A;
  }
  current_A = pid_step(&ctx->velocity_pid, &c->velocity_gains, reference - omega, omega,
                       c->velocity_ff_A_per_rad_s * reference, offset, lo, hi, dt, &saturated);
  ctx->current_limit_active = saturated;
  ctx->current_reference_A = current_A;
}

void kiwi_servo_control_tick(kiwi_servo_t *ctx) {
  const kiwi_servo_config_t *c;
  uint32_t now;
  if (ctx == NULL || !ctx->initialised) return;
  c = &ctx->config;
  now = now_us(ctx);

  /* transition 14 once the reaction is done: at once when it was "bridge off" */
  if (ctx->drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE && !ctx->power_enabled)
    ctx->drive_state = KIWI_CO402_FAULT;

  update_encoder(ctx);
  if (ctx->overcurrent_tripped) latch_fault(ctx, KIWI_FAULT_OVERCURRENT);
  if (ctx->encoder_cause_present) latch_fault(ctx, KIWI_FAULT_ENCODER);
  if (ctx->bus_voltage_filtered_V < c->undervoltage_V) latch_fault(ctx, KIWI_FAULT_UNDERVOLTAGE);
  if (ctx->bus_voltage_filtered_V > c->overvoltage_V) latch_fault(ctx, KIWI_FAULT_OVERVOLTAGE);
  if (c->rpdo_timeout_ms != 0u && ctx->drive_state == KIWI_CO402_OPERATION_ENABLED &&
      ctx->nmt_state == KIWI_CO_NMT_STATE_OPERATIONAL &&
      (uint32_t)(now - ctx->last_rpdo_us) > c->rpdo_timeout_ms * 1000u) {
    ctx->rpdo_link_alive = false;
    latch_fault(ctx, KIWI_FAULT_CAN_TIMEOUT);
  }

  if ((state_drives_motor(ctx->drive_state) || ctx->drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE) &&
      ctx->power_enabled) {
    run_loops(ctx);
    if (ctx->drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE && ctx->velocity_reference_rad_s == 0.0f &&
        ++ctx->reaction_hold_ticks >= c->fault_reaction_hold_ms * c->control_rate_hz / 1000u) {
      power_off(ctx);  /* the reaction is done: transition 14 in the next tick */
    }
  } else {
    ctx->current_reference_A = 0.0f;
    ctx->current_limit_active = false;
    ctx->velocity_reference_rad_s = measured_velocity_rad_s(ctx);
  }

  if (c->heartbeat_period_ms != 0u &&
      (uint32_t)(now - ctx->last_heartbeat_us) >= c->heartbeat_period_ms * 1000u) {
    /* advance by the period, not to now, so the mean rate is exact; resync
     * after a long stall instead of sending a burst */
    ctx->last_heartbeat_us += c->heartbeat_period_ms * 1000u;
    if ((uint32_t)(now - ctx->last_heartbeat_us) >= c->heartbeat_period_ms * 1000u)
      ctx->last_heartbeat_us = now;
    send_heartbeat(ctx, ctx->nmt_state);
  }
}

/* ---- Accessors ------------------------------------------------------------ */

uint16_t kiwi_servo_statusword(const kiwi_servo_t *ctx) {
  uint16_t sw;
  if (ctx == NULL || !ctx->initialised) return 0u;
  sw = (uint16_t)(kiwi_co402_statusword_state_bits(ctx->drive_state) | KIWI_SW_REMOTE);
  if (ctx->bus_voltage_filtered_V >= ctx->config.undervoltage_V) sw |= KIWI_SW_VOLTAGE_ENABLED;
  if (ctx->current_limit_active) sw |= KIWI_SW_INTERNAL_LIMIT;
  if (ctx->drive_state == KIWI_CO402_OPERATION_ENABLED) sw |= KIWI_SW_FOLLOWS_TARGET;
  if (ctx->fault_bits & KIWI_FAULT_FOLLOWING_ERROR) sw |= KIWI_SW_FOLLOWING_ERROR;
  return sw;
}

kiwi_co402_state_t kiwi_servo_drive_state(const kiwi_servo_t *ctx) {
  return ctx ? ctx->drive_state : KIWI_CO402_NOT_READY_TO_SWITCH_ON;
}

uint8_t kiwi_servo_nmt_state(const kiwi_servo_t *ctx) {
  return ctx ? ctx->nmt_state : (uint8_t)KIWI_CO_NMT_STATE_BOOTUP;
}

uint16_t kiwi_servo_fault_bits(const kiwi_servo_t *ctx) { return ctx ? ctx->fault_bits : 0u; }

int32_t kiwi_servo_position_inc(const kiwi_servo_t *ctx) {
  return ctx ? kiwi_co_u32_to_i32(ctx->position_inc) : 0;
}

float kiwi_servo_velocity_rad_s(const kiwi_servo_t *ctx) {
  return ctx ? measured_velocity_rad_s(ctx) : 0.0f;
}

float kiwi_servo_current_reference_A(const kiwi_servo_t *ctx) {
  return ctx ? ctx->current_reference_A : 0.0f;
}

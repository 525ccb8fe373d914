/* Brushed-DC servo amplifier: CANopen NMT + CiA 402 drive, faults, loops.
 * See include/kiwi_servo/kiwi_servo.h and firmware/README.md. */
#include "kiwi_servo/kiwi_servo.h"

#include <stddef.h>
#include <string.h>

#include "kiwi_protocol/kiwi_sdo.h"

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
static float maxf(float a, float b) { return a > b ? a : b; }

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
  c->sdo_timeout_ms = 1000u;
  c->product_code = 0x0001u;       /* object dictionary defaults (src/kiwi_od.c) */
  c->revision_number = 0x00010001u;
  c->serial_number = 0u;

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
  if (c->heartbeat_period_ms > 0xFFFFu) return KIWI_SERVO_ERR_CONFIG; /* 0x1017 is UNSIGNED16 */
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

/* 0x1003 (newest first, code | fault bits << 16) and 0x603F record every fault's EMCY code,
 * also one that NMT Stopped keeps off the bus. */
static void record_error(kiwi_servo_t *ctx, uint16_t code) {
  uint8_t i;
  ctx->error_code = code;
  if (code == KIWI_CO_EMCY_NO_ERROR) return;
  for (i = KIWI_OD_ERROR_HISTORY - 1u; i > 0u; --i) ctx->error_history[i] = ctx->error_history[i - 1u];
  ctx->error_history[0] = (uint32_t)code | ((uint32_t)ctx->fault_bits << 16);
  if (ctx->error_count < KIWI_OD_ERROR_HISTORY) ctx->error_count++;
}

static void send_emcy(kiwi_servo_t *ctx, uint16_t code) {
  kiwi_can_frame_t f;
  kiwi_co_emcy_t e;
  record_error(ctx, code);
  /* CiA 301: no EMCY in NMT Stopped; the fault stays latched and visible */
  if (ctx->nmt_state == KIWI_CO_NMT_STATE_STOPPED) return;
  if (ctx->cob_id_emcy & 0x80000000u) return; /* 0x1014 bit 31: EMCY not valid */
  e.error_code = code;
  e.error_register = kiwi_servo_error_register(ctx->fault_bits);
  e.fault_bits = ctx->fault_bits;
  if (kiwi_co_emcy_encode(&f, ctx->config.node_id, &e) == KIWI_CO_OK) {
    f.id = ctx->cob_id_emcy & KIWI_CAN_SFF_MASK;
    transmit(ctx, &f);
  }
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
  /* The ramp on the back-EMF estimate keeps the budget's magnitude: the estimate's error
   * would otherwise drive the current to its limit and the wheel past friction. */
  if (!ramping) ctx->reaction_current_limit_A = 0.0f;
  if (bit == KIWI_FAULT_ENCODER && may_ramp && ctx->torque_budget_held &&
      ctx->drive_state == KIWI_CO402_OPERATION_ENABLED)
    ctx->reaction_current_limit_A = maxf(ctx->positive_current_limit_A, ctx->negative_current_limit_A);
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
  ctx->target_velocity_mrad_s = 0;
  ctx->velocity_offset_mrad_s = 0;
  ctx->torque_offset_permille = 0;
  ctx->positive_torque_limit_permille = 0xFFFFu; /* 0x60E0/0x60E1 default: no limit */
  ctx->negative_torque_limit_permille = 0xFFFFu;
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

/* Mapping of one PDO as its table rows: every entry must be an existing object, mappable in
 * the PDO's direction, mapped with its full length; together at most 64 bits. */
static uint32_t check_mapping(const kiwi_servo_pdo_t *pdo, bool transmit_pdo, uint8_t count,
                              uint16_t *rows, uint8_t *bytes) {
  uint16_t table_rows;
  const kiwi_od_entry_t *table = kiwi_od_table(&table_rows);
  uint32_t bits = 0u;
  uint8_t i;
  for (i = 0u; i < count; ++i) {
    const uint32_t entry = pdo->map[i];
    const kiwi_od_entry_t *e = kiwi_od_find((uint16_t)(entry >> 16), (uint8_t)(entry >> 8), NULL);
    if (e == NULL) return KIWI_SDO_ABORT_NO_OBJECT;
    if (!(e->flags & (transmit_pdo ? KIWI_OD_FLAG_TPDO : KIWI_OD_FLAG_RPDO)) ||
        (entry & 0xFFu) != 8u * kiwi_od_type_size(e->data_type))
      return KIWI_SDO_ABORT_NOT_MAPPABLE;
    bits += entry & 0xFFu;
    if (rows) rows[i] = (uint16_t)(e - table);
  }
  (void)table_rows;
  if (bits > KIWI_OD_PDO_MAX_BITS) return KIWI_SDO_ABORT_MAP_LENGTH;
  if (bytes) *bytes = (uint8_t)(bits / 8u);
  return 0u;
}

static bool pdo_is_transmit(uint8_t instance) { return instance >= KIWI_OD_RPDO_COUNT; }

/* CiA 301 reset communication: the communication objects (0x1005, 0x1014, 0x1017, the PDOs)
 * take their power-on values; the PDO defaults are the table's. */
static void restore_communication_objects(kiwi_servo_t *ctx) {
  uint8_t i, k;
  for (i = 0u; i < KIWI_OD_RPDO_COUNT + KIWI_OD_TPDO_COUNT; ++i) {
    kiwi_servo_pdo_t *pdo = &ctx->pdo[i];
    const bool tx = pdo_is_transmit(i);
    const uint16_t number = (uint16_t)(tx ? i - KIWI_OD_RPDO_COUNT : i);
    /* the table's rows of one object are contiguous, sorted by subindex (sub 1, 2 / 0..8) */
    const kiwi_od_entry_t *comm = kiwi_od_find((uint16_t)((tx ? 0x1800u : 0x1400u) + number), 1u, NULL);
    const kiwi_od_entry_t *map = kiwi_od_find((uint16_t)((tx ? 0x1A00u : 0x1600u) + number), 0u, NULL);
    pdo->sync_count = 0u;
    pdo->count = 0u;
    pdo->bytes = 0u;
    if (comm == NULL || map == NULL) continue; /* cannot happen (test ObjectDictionary.*) */
    pdo->cob_id = comm[0].default_value + ctx->config.node_id;
    pdo->transmission_type = (uint8_t)comm[1].default_value;
    for (k = 0u; k < KIWI_OD_PDO_MAX_ENTRIES; ++k) pdo->map[k] = map[k + 1u].default_value;
    if (check_mapping(pdo, tx, (uint8_t)map[0].default_value, pdo->row, &pdo->bytes) == 0u)
      pdo->count = (uint8_t)map[0].default_value;
  }
  ctx->pdo[KIWI_OD_RPDO_COUNT + 1u].transmission_type = ctx->power_on_config.tpdo2_sync_divider;
  ctx->cob_id_sync = KIWI_CO_COB_SYNC;
  ctx->cob_id_emcy = KIWI_CO_COB_EMCY + ctx->config.node_id;
  ctx->config.heartbeat_period_ms = ctx->power_on_config.heartbeat_period_ms;
  ctx->sdo.state = 0u;
}

static void reset_communication(kiwi_servo_t *ctx) {
  restore_communication_objects(ctx);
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
  ctx->power_on_config = *config;
  ctx->hal = *hal;
  ctx->control_dt_s = 1.0f / (float)config->control_rate_hz;
  ctx->pwm_dt_s = 1.0f / (float)config->pwm_rate_hz;
  ctx->current_per_permille_A = config->rated_torque_mNm == 0u ? 0.0f
      : (float)config->rated_torque_mNm * 1e-6f / config->motor_kphi_V_s_per_rad;
  ctx->tx_dropped = 0u;
  ctx->rpdo3_ignored = 0u;
  ctx->reaction_current_limit_A = 0.0f;
  ctx->fault_bits = 0u;
  ctx->error_count = 0u;
  ctx->error_code = 0u;
  memset(ctx->error_history, 0, sizeof ctx->error_history);
  memset(&ctx->sdo, 0, sizeof ctx->sdo);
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
    ctx->config = ctx->power_on_config; /* gains written by SDO return to their power-on values */
    reset_application(ctx);
    reset_communication(ctx);
  } else if (nmt->command == KIWI_CO_NMT_RESET_COMMUNICATION) {
    reset_communication(ctx);
  } else {
    /* CiA 301 synchronous TPDOs (type n): counted from the first SYNC after entering
     * Operational, so TPDO n goes out on the n-th, 2n-th, ... SYNC of each Operational run */
    if (next == KIWI_CO_NMT_STATE_OPERATIONAL && ctx->nmt_state != KIWI_CO_NMT_STATE_OPERATIONAL) {
      uint8_t k;
      for (k = KIWI_OD_RPDO_COUNT; k < KIWI_OD_RPDO_COUNT + KIWI_OD_TPDO_COUNT; ++k) ctx->pdo[k].sync_count = 0u;
    }
    ctx->nmt_state = (uint8_t)next;
  }
}

/* ---- Process objects (RPDOs and SDO writes) -------------------------------- */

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

/* Values one RPDO (or one SDO write) brings, and which of them it brings. */
enum {
  RX_CONTROLWORD = 1u << 0,
  RX_TARGET_VELOCITY = 1u << 1,
  RX_MODE = 1u << 2,
  RX_TARGET_POSITION = 1u << 3,
  RX_VELOCITY_OFFSET = 1u << 4,
  RX_TORQUE = 1u << 5 /* 0x60B2, 0x60E0 or 0x60E1: the force budget */
};

typedef struct rx_values {
  uint8_t present;
  uint16_t controlword;
  int32_t target_velocity_mrad_s;
  int8_t mode;
  int32_t target_position_inc;
  int32_t velocity_offset_mrad_s;
} rx_values_t;

static void apply_controlword(kiwi_servo_t *ctx, uint16_t controlword) {
  const bool reset_edge = (controlword & KIWI_CW_FAULT_RESET) && !(ctx->last_controlword & KIWI_CW_FAULT_RESET);
  const kiwi_co402_command_t cmd = kiwi_co402_command_from_controlword(controlword);
  ctx->last_controlword = controlword;
  if (cmd == KIWI_CO402_CMD_FAULT_RESET) {
    if (reset_edge && ctx->drive_state == KIWI_CO402_FAULT) fault_reset(ctx);
    return;
  }
  if (ctx->drive_state == KIWI_CO402_FAULT || ctx->drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE) return;
  set_drive_state(ctx, kiwi_co402_next_state(ctx->drive_state, cmd));
}

/* Held only in Operation enabled: the budget is for the node's plan, which the drive follows
 * only there. Limits and offset beyond current_limit_A mean no more than the limit itself. */
static void apply_torque_budget(kiwi_servo_t *ctx) {
  const float limit = ctx->config.current_limit_A;
  const float k = ctx->current_per_permille_A;
  if (ctx->config.rated_torque_mNm == 0u) {
    ctx->rpdo3_ignored++;
    return;
  }
  if (ctx->drive_state == KIWI_CO402_FAULT_REACTION_ACTIVE && (ctx->fault_bits & KIWI_FAULT_ENCODER) &&
      ctx->reaction_current_limit_A > 0.0f) {
    /* the encoder-fault ramp's clamp follows the node's budget for its braking plan */
    ctx->reaction_current_limit_A = maxf(minf((float)ctx->positive_torque_limit_permille * k, limit),
                                         minf((float)ctx->negative_torque_limit_permille * k, limit));
    return;
  }
  if (ctx->drive_state != KIWI_CO402_OPERATION_ENABLED) return;
  ctx->torque_offset_A = clampf((float)ctx->torque_offset_permille * k, -limit, limit);
  ctx->positive_current_limit_A = minf((float)ctx->positive_torque_limit_permille * k, limit);
  ctx->negative_current_limit_A = minf((float)ctx->negative_torque_limit_permille * k, limit);
  ctx->torque_budget_held = true;
}

/* The effect of received process values, in the order of the default frames: RPDO1
 * (target, mode, then the controlword's transition), RPDO2, then RPDO3's budget (after the
 * controlword, so a budget in the enabling frame is kept). Only PDOs feed the watchdog, and
 * a budget alone does not: RPDO1/RPDO2 carry the commands it guards. */
static void apply_rx(kiwi_servo_t *ctx, const rx_values_t *rx, bool from_pdo) {
  if (from_pdo && (rx->present & (uint8_t)~RX_TORQUE)) note_rpdo(ctx);
  if (rx->present & RX_TARGET_VELOCITY) {
    ctx->target_velocity_mrad_s = rx->target_velocity_mrad_s;
    note_target(ctx, (float)rx->target_velocity_mrad_s * 0.001f);
  }
  if ((rx->present & RX_MODE) && (rx->mode == KIWI_CO_MODE_CSV || rx->mode == KIWI_CO_MODE_CSP) &&
      rx->mode != ctx->mode_of_operation) {
    ctx->mode_of_operation = rx->mode;
    /* bumpless mode change: csp starts by holding the present position */
    ctx->target_position_inc = kiwi_co_u32_to_i32(ctx->position_inc);
    ctx->velocity_offset_rad_s = 0.0f;
    pid_reset(&ctx->position_pid, 0.0f);
  }
  if (rx->present & RX_TARGET_POSITION) ctx->target_position_inc = rx->target_position_inc;
  if (rx->present & RX_VELOCITY_OFFSET) {
    ctx->velocity_offset_mrad_s = rx->velocity_offset_mrad_s;
    ctx->velocity_offset_rad_s = (float)rx->velocity_offset_mrad_s * 0.001f;
  }
  if (rx->present & RX_CONTROLWORD) apply_controlword(ctx, rx->controlword);
  if (rx->present & RX_TORQUE) apply_torque_budget(ctx);
}

/* ---- Object dictionary values ------------------------------------------------ */

static uint32_t float_bits(float x) {
  uint32_t u;
  memcpy(&u, &x, sizeof u);
  return u;
}

static float bits_float(uint32_t u) {
  float x;
  memcpy(&x, &u, sizeof x);
  return x;
}

static bool type_signed(uint16_t t) {
  return t == KIWI_OD_TYPE_INTEGER8 || t == KIWI_OD_TYPE_INTEGER16 || t == KIWI_OD_TYPE_INTEGER32;
}

/* A raw value of the row's size as a signed number (sign-extended) */
static int32_t raw_to_i32(uint16_t t, uint32_t raw) {
  switch (t) {
    case KIWI_OD_TYPE_INTEGER8: return (int32_t)(raw & 0xFFu) - ((raw & 0x80u) ? 256 : 0);
    case KIWI_OD_TYPE_INTEGER16: return kiwi_co_u16_to_i16((uint16_t)raw);
    default: return kiwi_co_u32_to_i32(raw);
  }
}

static kiwi_servo_pid_gains_t *gains_of(kiwi_servo_t *ctx, uint8_t var) {
  return var == KIWI_OD_VAR_POSITION_GAINS ? &ctx->config.position_gains : &ctx->config.velocity_gains;
}

/* The value of a row, raw (the low bytes of its size count). Strings are not read here. */
static uint32_t od_get(kiwi_servo_t *ctx, const kiwi_od_entry_t *e) {
  const kiwi_servo_pdo_t *pdo = &ctx->pdo[e->instance < KIWI_OD_RPDO_COUNT + KIWI_OD_TPDO_COUNT ? e->instance : 0u];
  switch ((kiwi_od_var_t)e->var) {
    case KIWI_OD_VAR_CONST: return e->default_value;
    case KIWI_OD_VAR_ERROR_REGISTER: return kiwi_servo_error_register(ctx->fault_bits);
    case KIWI_OD_VAR_ERROR_COUNT: return ctx->error_count;
    case KIWI_OD_VAR_ERROR_FIELD:
      return e->instance < ctx->error_count ? ctx->error_history[e->instance] : 0u;
    case KIWI_OD_VAR_COB_SYNC: return ctx->cob_id_sync;
    case KIWI_OD_VAR_COB_EMCY: return ctx->cob_id_emcy;
    case KIWI_OD_VAR_HEARTBEAT_MS: return ctx->config.heartbeat_period_ms;
    case KIWI_OD_VAR_PRODUCT_CODE: return ctx->config.product_code;
    case KIWI_OD_VAR_REVISION: return ctx->config.revision_number;
    case KIWI_OD_VAR_SERIAL: return ctx->config.serial_number;
    case KIWI_OD_VAR_PDO_COB_ID: return pdo->cob_id;
    case KIWI_OD_VAR_PDO_TRANSMISSION: return pdo->transmission_type;
    case KIWI_OD_VAR_PDO_MAP_COUNT: return pdo->count;
    case KIWI_OD_VAR_PDO_MAP_ENTRY: return pdo->map[(e->subindex - 1u) % KIWI_OD_PDO_MAX_ENTRIES];
    case KIWI_OD_VAR_RESTORE_PDO: return 0u; /* write-only: the server never reads it */
    case KIWI_OD_VAR_FAULT_BITS: return ctx->fault_bits;
    case KIWI_OD_VAR_CURRENT_ACTUAL: return (uint16_t)kiwi_co_round_sat_i16(ctx->current_measured_A * 1000.0f);
    case KIWI_OD_VAR_CURRENT_DEMAND: return (uint16_t)kiwi_co_round_sat_i16(ctx->current_reference_A * 1000.0f);
    case KIWI_OD_VAR_VELOCITY_GAINS:
    case KIWI_OD_VAR_POSITION_GAINS: {
      const kiwi_servo_pid_gains_t *g = gains_of(ctx, e->var);
      switch (e->instance) {
        case 1: return (uint32_t)g->type;
        case 2: return float_bits(g->kp);
        case 3: return float_bits(g->ki);
        default: return float_bits(g->kd);
      }
    }
    case KIWI_OD_VAR_CURRENT_GAINS:
      return float_bits(e->instance == 1u ? ctx->config.current_kp_V_per_A : ctx->config.current_ki_V_per_As);
    case KIWI_OD_VAR_ERROR_CODE: return ctx->error_code;
    case KIWI_OD_VAR_CONTROLWORD: return ctx->last_controlword;
    case KIWI_OD_VAR_STATUSWORD: return kiwi_servo_statusword(ctx);
    case KIWI_OD_VAR_MODE:
    case KIWI_OD_VAR_MODE_DISPLAY: return (uint8_t)ctx->mode_of_operation;
    case KIWI_OD_VAR_POSITION_ACTUAL: return ctx->position_inc;
    case KIWI_OD_VAR_VELOCITY_ACTUAL:
      return (uint32_t)kiwi_co_round_sat_i32(measured_velocity_rad_s(ctx) * 1000.0f);
    case KIWI_OD_VAR_VELOCITY_ACTUAL_DRAD_S:
      return (uint16_t)kiwi_co_round_sat_i16(measured_velocity_rad_s(ctx) * 10.0f);
    case KIWI_OD_VAR_RATED_TORQUE: return ctx->config.rated_torque_mNm;
    case KIWI_OD_VAR_DC_LINK_VOLTAGE: return kiwi_co_round_sat_u32(ctx->bus_voltage_filtered_V * 1000.0f);
    case KIWI_OD_VAR_DC_LINK_VOLTAGE_MV16: return kiwi_co_round_sat_u16(ctx->bus_voltage_filtered_V * 1000.0f);
    case KIWI_OD_VAR_TARGET_POSITION: return (uint32_t)ctx->target_position_inc;
    case KIWI_OD_VAR_VELOCITY_OFFSET: return (uint32_t)ctx->velocity_offset_mrad_s;
    case KIWI_OD_VAR_TORQUE_OFFSET: return (uint16_t)ctx->torque_offset_permille;
    case KIWI_OD_VAR_POSITIVE_TORQUE_LIMIT: return ctx->positive_torque_limit_permille;
    case KIWI_OD_VAR_NEGATIVE_TORQUE_LIMIT: return ctx->negative_torque_limit_permille;
    case KIWI_OD_VAR_TARGET_VELOCITY: return (uint32_t)ctx->target_velocity_mrad_s;
  }
  return 0u;
}

/* A process value of an RPDO or SDO write into rx (no effect yet). false: not a process value. */
static bool stage_rx(kiwi_servo_t *ctx, rx_values_t *rx, const kiwi_od_entry_t *e, uint32_t raw) {
  switch (e->var) {
    case KIWI_OD_VAR_CONTROLWORD: rx->controlword = (uint16_t)raw; rx->present |= RX_CONTROLWORD; return true;
    case KIWI_OD_VAR_TARGET_VELOCITY:
      rx->target_velocity_mrad_s = kiwi_co_u32_to_i32(raw);
      rx->present |= RX_TARGET_VELOCITY;
      return true;
    case KIWI_OD_VAR_MODE: rx->mode = (int8_t)raw_to_i32(KIWI_OD_TYPE_INTEGER8, raw); rx->present |= RX_MODE; return true;
    case KIWI_OD_VAR_TARGET_POSITION:
      rx->target_position_inc = kiwi_co_u32_to_i32(raw);
      rx->present |= RX_TARGET_POSITION;
      return true;
    case KIWI_OD_VAR_VELOCITY_OFFSET:
      rx->velocity_offset_mrad_s = kiwi_co_u32_to_i32(raw);
      rx->present |= RX_VELOCITY_OFFSET;
      return true;
    /* the budget's parts are kept as received: a mapping may bring only some of them */
    case KIWI_OD_VAR_TORQUE_OFFSET:
      ctx->torque_offset_permille = kiwi_co_u16_to_i16((uint16_t)raw);
      rx->present |= RX_TORQUE;
      return true;
    case KIWI_OD_VAR_POSITIVE_TORQUE_LIMIT:
      ctx->positive_torque_limit_permille = (uint16_t)raw;
      rx->present |= RX_TORQUE;
      return true;
    case KIWI_OD_VAR_NEGATIVE_TORQUE_LIMIT:
      ctx->negative_torque_limit_permille = (uint16_t)raw;
      rx->present |= RX_TORQUE;
      return true;
    default: return false;
  }
}

static bool cob_id_standard(uint32_t v) { return (v & 0x3FFFF800u) == 0u; } /* no bit 29, no 11..28 */

/* CiA 301's restricted identifiers (NMT, node guarding, SDO, heartbeat, ...): no PDO there. */
static bool cob_id_restricted(uint32_t id) {
  return id <= 0x07Fu || (id >= 0x101u && id <= 0x180u) || (id >= 0x581u && id <= 0x5FFu) ||
         (id >= 0x601u && id <= 0x67Fu) || (id >= 0x6E0u && id <= 0x6FFu) || id >= 0x701u;
}

static uint32_t set_pdo_cob_id(kiwi_servo_pdo_t *pdo, uint32_t v) {
  const bool valid_now = (pdo->cob_id & 0x80000000u) == 0u;
  const bool valid_next = (v & 0x80000000u) == 0u;
  if (!cob_id_standard(v) || cob_id_restricted(v & KIWI_CAN_SFF_MASK)) return KIWI_SDO_ABORT_VALUE_RANGE;
  /* CiA 301: the identifier of a valid PDO changes only through "not valid" */
  if (valid_now && valid_next && ((v ^ pdo->cob_id) & KIWI_CAN_SFF_MASK) != 0u) return KIWI_SDO_ABORT_VALUE_RANGE;
  pdo->cob_id = v;
  return 0u;
}

static void restore_default_pdos(kiwi_servo_t *ctx) {
  /* the communication objects other than the PDOs keep their values */
  const uint32_t sync = ctx->cob_id_sync, emcy = ctx->cob_id_emcy, heartbeat = ctx->config.heartbeat_period_ms;
  restore_communication_objects(ctx);
  ctx->cob_id_sync = sync;
  ctx->cob_id_emcy = emcy;
  ctx->config.heartbeat_period_ms = heartbeat;
}

/* Write a checked value (size and range already checked); 0 or the abort code. */
static uint32_t od_set(kiwi_servo_t *ctx, const kiwi_od_entry_t *e, uint32_t raw) {
  kiwi_servo_pdo_t *pdo = &ctx->pdo[e->instance < KIWI_OD_RPDO_COUNT + KIWI_OD_TPDO_COUNT ? e->instance : 0u];
  rx_values_t rx;
  rx.present = 0u;
  if (stage_rx(ctx, &rx, e, raw)) {
    if ((rx.present & RX_MODE) && rx.mode != KIWI_CO_MODE_CSV && rx.mode != KIWI_CO_MODE_CSP)
      return KIWI_SDO_ABORT_VALUE_RANGE;
    apply_rx(ctx, &rx, false);
    return 0u;
  }
  switch (e->var) {
    case KIWI_OD_VAR_ERROR_COUNT: /* only 0 passes the range: clear the history */
      ctx->error_count = 0u;
      memset(ctx->error_history, 0, sizeof ctx->error_history);
      return 0u;
    case KIWI_OD_VAR_COB_SYNC:
      /* bit 30 would make this device the SYNC producer: it is not one */
      if (!cob_id_standard(raw) || (raw & 0xC0000000u) != 0u) return KIWI_SDO_ABORT_VALUE_RANGE;
      ctx->cob_id_sync = raw;
      return 0u;
    case KIWI_OD_VAR_COB_EMCY:
      if (!cob_id_standard(raw) || (raw & 0x40000000u) != 0u) return KIWI_SDO_ABORT_VALUE_RANGE;
      ctx->cob_id_emcy = raw;
      return 0u;
    case KIWI_OD_VAR_HEARTBEAT_MS:
      ctx->config.heartbeat_period_ms = raw & 0xFFFFu;
      ctx->last_heartbeat_us = now_us(ctx); /* the new period starts now */
      return 0u;
    case KIWI_OD_VAR_PDO_COB_ID: return set_pdo_cob_id(pdo, raw);
    case KIWI_OD_VAR_PDO_TRANSMISSION:
      pdo->transmission_type = (uint8_t)raw;
      pdo->sync_count = 0u;
      return 0u;
    case KIWI_OD_VAR_PDO_MAP_COUNT: {
      /* CiA 301 dynamic mapping, step 4: the entries must form a valid mapping */
      uint16_t rows[KIWI_OD_PDO_MAX_ENTRIES];
      uint8_t bytes = 0u;
      uint32_t rc;
      if ((pdo->cob_id & 0x80000000u) == 0u) return KIWI_SDO_ABORT_UNSUPPORTED; /* step 1 first */
      rc = check_mapping(pdo, pdo_is_transmit(e->instance), (uint8_t)raw, rows, &bytes);
      if (rc != 0u) return rc;
      memcpy(pdo->row, rows, sizeof rows);
      pdo->count = (uint8_t)raw;
      pdo->bytes = bytes;
      return 0u;
    }
    case KIWI_OD_VAR_PDO_MAP_ENTRY: {
      kiwi_servo_pdo_t probe = *pdo;
      uint32_t rc;
      /* steps 1 and 2 first: the PDO not valid, its count 0 */
      if ((pdo->cob_id & 0x80000000u) == 0u || pdo->count != 0u) return KIWI_SDO_ABORT_UNSUPPORTED;
      probe.map[0] = raw;
      rc = check_mapping(&probe, pdo_is_transmit(e->instance), 1u, NULL, NULL);
      if (rc != 0u) return rc;
      pdo->map[e->subindex - 1u] = raw;
      return 0u;
    }
    case KIWI_OD_VAR_RESTORE_PDO:
      if (raw != KIWI_OD_RESTORE_SIGNATURE) return KIWI_SDO_ABORT_STORE;
      restore_default_pdos(ctx);
      return 0u;
    case KIWI_OD_VAR_VELOCITY_GAINS:
    case KIWI_OD_VAR_POSITION_GAINS: {
      kiwi_servo_pid_gains_t *g = gains_of(ctx, e->var);
      const float x = bits_float(raw);
      if (e->instance == 1u) {
        g->type = (kiwi_servo_controller_t)raw;
        return 0u;
      }
      if (!(x >= 0.0f && x < 1e30f)) return KIWI_SDO_ABORT_VALUE_RANGE; /* also NaN */
      if (e->instance == 2u) g->kp = x;
      else if (e->instance == 3u) g->ki = x;
      else g->kd = x;
      return 0u;
    }
    case KIWI_OD_VAR_CURRENT_GAINS: {
      const float x = bits_float(raw);
      if (!(x >= 0.0f && x < 1e30f)) return KIWI_SDO_ABORT_VALUE_RANGE;
      if (e->instance == 1u) ctx->config.current_kp_V_per_A = x;
      else ctx->config.current_ki_V_per_As = x;
      return 0u;
    }
    default: return KIWI_SDO_ABORT_READ_ONLY; /* unreachable: the table marks these ro */
  }
}

/* A write as the SDO server checks it: access, NMT state, range; then od_set. */
static uint32_t od_write(kiwi_servo_t *ctx, const kiwi_od_entry_t *e, uint32_t raw) {
  if (e->flags & KIWI_OD_FLAG_RANGE) {
    if (type_signed(e->data_type) ? (raw_to_i32(e->data_type, raw) < e->low || raw_to_i32(e->data_type, raw) > e->high)
                                  : (raw < (uint32_t)e->low || raw > (uint32_t)e->high))
      return KIWI_SDO_ABORT_VALUE_RANGE;
  }
  return od_set(ctx, e, raw);
}

static uint32_t od_write_allowed(const kiwi_servo_t *ctx, const kiwi_od_entry_t *e) {
  if (e->access == KIWI_OD_RO || e->access == KIWI_OD_CONST) return KIWI_SDO_ABORT_READ_ONLY;
  if ((e->flags & KIWI_OD_FLAG_PREOP) && ctx->nmt_state != KIWI_CO_NMT_STATE_PRE_OPERATIONAL)
    return KIWI_SDO_ABORT_STATE;
  if ((e->flags & KIWI_OD_FLAG_OPERATIONAL) && ctx->nmt_state != KIWI_CO_NMT_STATE_OPERATIONAL)
    return KIWI_SDO_ABORT_STATE;
  return 0u;
}

/* ---- SDO server ---------------------------------------------------------------- */

enum { SDO_IDLE = 0, SDO_DOWNLOAD = 1, SDO_UPLOAD = 2 };

static void sdo_abort(kiwi_servo_t *ctx, uint16_t index, uint8_t subindex, uint32_t code) {
  kiwi_can_frame_t f;
  ctx->sdo.state = SDO_IDLE;
  if (kiwi_sdo_encode_abort(&f, KIWI_SDO_COB_RESPONSE, ctx->config.node_id, index, subindex, code) == KIWI_CO_OK)
    transmit(ctx, &f);
}

static const kiwi_od_entry_t *sdo_find(kiwi_servo_t *ctx, uint16_t index, uint8_t subindex) {
  int index_exists = 0;
  const kiwi_od_entry_t *e = kiwi_od_find(index, subindex, &index_exists);
  if (e == NULL)
    sdo_abort(ctx, index, subindex, index_exists ? KIWI_SDO_ABORT_NO_SUBINDEX : KIWI_SDO_ABORT_NO_OBJECT);
  return e;
}

static uint16_t row_of(const kiwi_od_entry_t *e) {
  uint16_t n;
  return (uint16_t)(e - kiwi_od_table(&n));
}

static void sdo_upload_initiate(kiwi_servo_t *ctx, const kiwi_sdo_msg_t *m) {
  const kiwi_od_entry_t *e = sdo_find(ctx, m->index, m->subindex);
  kiwi_can_frame_t f;
  uint8_t data[4];
  uint8_t size, i;
  uint32_t raw;
  if (e == NULL) return;
  if (e->access == KIWI_OD_WO) {
    sdo_abort(ctx, m->index, m->subindex, KIWI_SDO_ABORT_WRITE_ONLY);
    return;
  }
  if (e->data_type == KIWI_OD_TYPE_VISIBLE_STRING) {
    const uint32_t length = (uint32_t)strlen(e->text);
    if (length <= KIWI_SDO_EXPEDITED_MAX && length > 0u) {
      if (kiwi_sdo_encode_upload_expedited(&f, ctx->config.node_id, m->index, m->subindex,
                                           (const uint8_t *)e->text, (uint8_t)length) == KIWI_CO_OK)
        transmit(ctx, &f);
      ctx->sdo.state = SDO_IDLE;
      return;
    }
    ctx->sdo.state = SDO_UPLOAD;
    ctx->sdo.toggle = 0u;
    ctx->sdo.index = m->index;
    ctx->sdo.subindex = m->subindex;
    ctx->sdo.row = row_of(e);
    ctx->sdo.size = length;
    ctx->sdo.offset = 0u;
    if (kiwi_sdo_encode_upload_initiate_response(&f, ctx->config.node_id, m->index, m->subindex, length) == KIWI_CO_OK)
      transmit(ctx, &f);
    return;
  }
  size = kiwi_od_type_size(e->data_type);
  raw = od_get(ctx, e);
  for (i = 0u; i < size; ++i) data[i] = (uint8_t)(raw >> (8u * i));
  ctx->sdo.state = SDO_IDLE;
  if (kiwi_sdo_encode_upload_expedited(&f, ctx->config.node_id, m->index, m->subindex, data, size) == KIWI_CO_OK)
    transmit(ctx, &f);
}

static void sdo_upload_segment(kiwi_servo_t *ctx, const kiwi_sdo_msg_t *m) {
  uint16_t n;
  const kiwi_od_entry_t *e = &kiwi_od_table(&n)[ctx->sdo.row];
  kiwi_can_frame_t f;
  uint32_t left;
  uint8_t len, last;
  if (ctx->sdo.state != SDO_UPLOAD) {
    sdo_abort(ctx, ctx->sdo.index, ctx->sdo.subindex, KIWI_SDO_ABORT_COMMAND);
    return;
  }
  if (m->toggle != ctx->sdo.toggle) {
    sdo_abort(ctx, ctx->sdo.index, ctx->sdo.subindex, KIWI_SDO_ABORT_TOGGLE);
    return;
  }
  left = ctx->sdo.size - ctx->sdo.offset;
  len = (uint8_t)(left > KIWI_SDO_SEGMENT_MAX ? KIWI_SDO_SEGMENT_MAX : left);
  last = (uint8_t)(left <= KIWI_SDO_SEGMENT_MAX);
  if (kiwi_sdo_encode_upload_segment(&f, ctx->config.node_id, ctx->sdo.toggle,
                                     (const uint8_t *)e->text + ctx->sdo.offset, len, last) == KIWI_CO_OK)
    transmit(ctx, &f);
  ctx->sdo.offset += len;
  ctx->sdo.toggle ^= 1u;
  if (last) ctx->sdo.state = SDO_IDLE;
}

/* Write the downloaded bytes; answer with `response` or the abort. */
static void sdo_finish_download(kiwi_servo_t *ctx, const kiwi_od_entry_t *e, const uint8_t *data,
                                const kiwi_can_frame_t *response) {
  uint32_t raw = 0u, rc;
  uint8_t i;
  for (i = 0u; i < kiwi_od_type_size(e->data_type); ++i) raw |= (uint32_t)data[i] << (8u * i);
  ctx->sdo.state = SDO_IDLE;
  rc = od_write(ctx, e, raw);
  if (rc != 0u) {
    sdo_abort(ctx, e->index, e->subindex, rc);
    return;
  }
  transmit(ctx, response);
}

static void sdo_download_initiate(kiwi_servo_t *ctx, const kiwi_sdo_msg_t *m) {
  const kiwi_od_entry_t *e = sdo_find(ctx, m->index, m->subindex);
  kiwi_can_frame_t f;
  uint32_t rc;
  uint8_t size;
  if (e == NULL) return;
  rc = od_write_allowed(ctx, e);
  if (rc != 0u) {
    sdo_abort(ctx, m->index, m->subindex, rc);
    return;
  }
  size = kiwi_od_type_size(e->data_type);
  if ((m->size_indicated && m->size != size) || (m->expedited && m->len < size)) {
    sdo_abort(ctx, m->index, m->subindex, KIWI_SDO_ABORT_LENGTH);
    return;
  }
  if (kiwi_sdo_encode_download_response(&f, ctx->config.node_id, m->index, m->subindex) != KIWI_CO_OK) return;
  if (m->expedited) {
    sdo_finish_download(ctx, e, m->data, &f);
    return;
  }
  ctx->sdo.state = SDO_DOWNLOAD;
  ctx->sdo.toggle = 0u;
  ctx->sdo.index = m->index;
  ctx->sdo.subindex = m->subindex;
  ctx->sdo.row = row_of(e);
  ctx->sdo.size = m->size_indicated ? m->size : 0u;
  ctx->sdo.offset = 0u;
  transmit(ctx, &f);
}

static void sdo_download_segment(kiwi_servo_t *ctx, const kiwi_sdo_msg_t *m) {
  uint16_t n;
  const kiwi_od_entry_t *e = &kiwi_od_table(&n)[ctx->sdo.row];
  kiwi_can_frame_t f;
  uint8_t i;
  if (ctx->sdo.state != SDO_DOWNLOAD) {
    sdo_abort(ctx, ctx->sdo.index, ctx->sdo.subindex, KIWI_SDO_ABORT_COMMAND);
    return;
  }
  if (m->toggle != ctx->sdo.toggle) {
    sdo_abort(ctx, ctx->sdo.index, ctx->sdo.subindex, KIWI_SDO_ABORT_TOGGLE);
    return;
  }
  if (ctx->sdo.offset + m->len > kiwi_od_type_size(e->data_type)) {
    sdo_abort(ctx, ctx->sdo.index, ctx->sdo.subindex, KIWI_SDO_ABORT_LENGTH);
    return;
  }
  for (i = 0u; i < m->len; ++i) ctx->sdo.buffer[ctx->sdo.offset + i] = m->data[i];
  ctx->sdo.offset += m->len;
  if (kiwi_sdo_encode_download_segment_response(&f, ctx->config.node_id, ctx->sdo.toggle) != KIWI_CO_OK) return;
  ctx->sdo.toggle ^= 1u;
  if (!m->last) {
    transmit(ctx, &f);
    return;
  }
  if (ctx->sdo.offset != kiwi_od_type_size(e->data_type)) {
    sdo_abort(ctx, ctx->sdo.index, ctx->sdo.subindex, KIWI_SDO_ABORT_LENGTH);
    return;
  }
  sdo_finish_download(ctx, e, ctx->sdo.buffer, &f);
}

static void handle_sdo(kiwi_servo_t *ctx, const kiwi_can_frame_t *frame) {
  kiwi_sdo_msg_t m;
  const int rc = kiwi_sdo_decode_request(frame, ctx->config.node_id, &m);
  if (rc == KIWI_CO_ERR_VALUE) { /* block transfer or reserved command specifier */
    sdo_abort(ctx, kiwi_co_get_u16(&frame->data[1]), frame->data[3], KIWI_SDO_ABORT_COMMAND);
    return;
  }
  if (rc != KIWI_CO_OK) return; /* not an SDO frame (RTR, DLC other than 8) */
  ctx->sdo.last_us = now_us(ctx);
  switch (m.kind) {
    case KIWI_SDO_ABORT: ctx->sdo.state = SDO_IDLE; break; /* the client gave up: no answer */
    case KIWI_SDO_REQ_UPLOAD_INITIATE: sdo_upload_initiate(ctx, &m); break;
    case KIWI_SDO_REQ_UPLOAD_SEGMENT: sdo_upload_segment(ctx, &m); break;
    case KIWI_SDO_REQ_DOWNLOAD_INITIATE: sdo_download_initiate(ctx, &m); break;
    case KIWI_SDO_REQ_DOWNLOAD_SEGMENT: sdo_download_segment(ctx, &m); break;
    default: break;
  }
}

static void check_sdo_timeout(kiwi_servo_t *ctx, uint32_t now) {
  if (ctx->sdo.state != SDO_IDLE && ctx->config.sdo_timeout_ms != 0u &&
      (uint32_t)(now - ctx->sdo.last_us) > ctx->config.sdo_timeout_ms * 1000u)
    sdo_abort(ctx, ctx->sdo.index, ctx->sdo.subindex, KIWI_SDO_ABORT_TIMEOUT);
}

/* ---- PDOs (table driven: the mapping objects decide the frames) ---------------- */

static bool frame_matches(const kiwi_can_frame_t *f, uint32_t cob_id) {
  return (f->flags & (KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR | KIWI_CAN_FLAG_ERROR)) == 0u &&
         f->id == (cob_id & KIWI_CAN_SFF_MASK);
}

/* An RPDO whose length is not the mapped one is ignored (CiA 301 would also send an EMCY). */
static bool handle_rpdos(kiwi_servo_t *ctx, const kiwi_can_frame_t *f) {
  uint16_t n;
  const kiwi_od_entry_t *table = kiwi_od_table(&n);
  uint8_t k, i, j;
  for (k = 0u; k < KIWI_OD_RPDO_COUNT; ++k) {
    const kiwi_servo_pdo_t *pdo = &ctx->pdo[k];
    rx_values_t rx;
    uint8_t offset = 0u;
    if ((pdo->cob_id & 0x80000000u) || !frame_matches(f, pdo->cob_id)) continue;
    if (f->dlc != pdo->bytes) return true;
    rx.present = 0u;
    for (i = 0u; i < pdo->count; ++i) {
      const kiwi_od_entry_t *e = &table[pdo->row[i]];
      const uint8_t size = kiwi_od_type_size(e->data_type);
      uint32_t raw = 0u;
      if (offset + size > KIWI_CAN_MAX_DLC) break; /* cannot happen: mappings are <= 64 bits */
      for (j = 0u; j < size; ++j) raw |= (uint32_t)f->data[offset + j] << (8u * j);
      offset = (uint8_t)(offset + size);
      (void)stage_rx(ctx, &rx, e, raw);
    }
    apply_rx(ctx, &rx, true);
    return true;
  }
  return false;
}

static void handle_sync(kiwi_servo_t *ctx) {
  uint16_t n;
  const kiwi_od_entry_t *table = kiwi_od_table(&n);
  uint8_t k, i, j;
  for (k = KIWI_OD_RPDO_COUNT; k < KIWI_OD_RPDO_COUNT + KIWI_OD_TPDO_COUNT; ++k) {
    kiwi_servo_pdo_t *pdo = &ctx->pdo[k];
    kiwi_can_frame_t f;
    uint8_t offset = 0u;
    if (pdo->cob_id & 0x80000000u) continue;
    if (++pdo->sync_count < pdo->transmission_type) continue;
    pdo->sync_count = 0u;
    kiwi_co_frame_init(&f, pdo->cob_id & KIWI_CAN_SFF_MASK, pdo->bytes);
    for (i = 0u; i < pdo->count; ++i) {
      const kiwi_od_entry_t *e = &table[pdo->row[i]];
      const uint8_t size = kiwi_od_type_size(e->data_type);
      uint32_t raw;
      if (offset + size > KIWI_CAN_MAX_DLC) break; /* cannot happen: mappings are <= 64 bits */
      raw = od_get(ctx, e);
      for (j = 0u; j < size; ++j) f.data[offset + j] = (uint8_t)(raw >> (8u * j));
      offset = (uint8_t)(offset + size);
    }
    transmit(ctx, &f);
  }
}

static bool is_sync(const kiwi_servo_t *ctx, const kiwi_can_frame_t *f) {
  kiwi_can_frame_t probe;
  if (!frame_matches(f, ctx->cob_id_sync)) return false;
  probe = *f;
  probe.id = KIWI_CO_COB_SYNC; /* the codec's checks of DLC and counter, on 0x1005's id */
  return kiwi_co_sync_decode(&probe, NULL) == KIWI_CO_OK;
}

void kiwi_servo_on_can_frame(kiwi_servo_t *ctx, const kiwi_can_frame_t *frame) {
  kiwi_co_nmt_t nmt;
  if (ctx == NULL || frame == NULL || !ctx->initialised) return;

  if (kiwi_co_nmt_decode(frame, &nmt) == KIWI_CO_OK) {
    handle_nmt(ctx, &nmt);
    return;
  }
  /* SDO in Pre-operational and Operational (CiA 301: not in Stopped) */
  if (frame->id == (uint32_t)KIWI_SDO_COB_REQUEST + ctx->config.node_id &&
      (ctx->nmt_state == KIWI_CO_NMT_STATE_PRE_OPERATIONAL || ctx->nmt_state == KIWI_CO_NMT_STATE_OPERATIONAL)) {
    handle_sdo(ctx, frame);
    return;
  }
  /* PDOs and SYNC exist only in Operational */
  if (ctx->nmt_state != KIWI_CO_NMT_STATE_OPERATIONAL) return;
  if (is_sync(ctx, frame)) {
    handle_sync(ctx);
  } else {
    (void)handle_rpdos(ctx, frame);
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
    if ((ctx->fault_bits & KIWI_FAULT_ENCODER) && ctx->reaction_current_limit_A > 0.0f) {
      lo = -ctx->reaction_current_limit_A;
      hi = ctx->reaction_current_limit_A;
    }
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

  check_sdo_timeout(ctx, now);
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

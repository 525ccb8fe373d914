/* Brushed-DC servo amplifier: CANopen CiA 402 drive with a current loop at the
 * PWM rate and a velocity/position loop at the control rate.
 *
 * Portable C99, no heap, no global or static mutable state: everything lives in
 * one kiwi_servo_t per amplifier, the hardware is reached only through the
 * kiwi_servo_hal_t function pointers, so several amplifiers (and the host
 * tests / simulator) run side by side in one process.
 *
 * Calling context: kiwi_servo_pwm_tick() may preempt the other entry points
 * (it shares only single-word fields with them). kiwi_servo_on_can_frame() and
 * kiwi_servo_control_tick() must not preempt each other (same IRQ priority or
 * one main loop). */
#ifndef KIWI_SERVO_KIWI_SERVO_H
#define KIWI_SERVO_KIWI_SERVO_H

#include <stdbool.h>
#include <stdint.h>

#include "kiwi_protocol/can_frame.h"
#include "kiwi_protocol/kiwi_canopen.h"
#include "kiwi_servo/kiwi_od.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum kiwi_servo_status {
  KIWI_SERVO_OK = 0,
  KIWI_SERVO_ERR_NULL = -1,          /* ctx, config or hal NULL */
  KIWI_SERVO_ERR_HAL = -2,           /* a HAL function pointer is NULL */
  KIWI_SERVO_ERR_NODE_ID = -3,       /* node id outside 1..127 */
  KIWI_SERVO_ERR_CONTROL_RATE = -4,  /* control rate outside 500..3000 Hz */
  KIWI_SERVO_ERR_PWM_RATE = -5,      /* PWM rate below 4x the control rate or above 100 kHz */
  KIWI_SERVO_ERR_CONFIG = -6,        /* another parameter out of range */
  KIWI_SERVO_ERR_NOT_INITIALISED = -7
} kiwi_servo_status_t;

enum {
  KIWI_SERVO_CONTROL_RATE_MIN_HZ = 500,
  KIWI_SERVO_CONTROL_RATE_MAX_HZ = 3000,
  KIWI_SERVO_CONTROL_RATE_DEFAULT_HZ = 1000,
  KIWI_SERVO_PWM_RATE_MAX_HZ = 100000
};

/* Hardware abstraction. Every pointer is required; user is passed back. */
typedef struct kiwi_servo_hal {
  void *user;
  /* Duty of half-bridge A and B, 0..1 each; motor voltage = (a - b) * V_bus.
   * 0.5/0.5 drives zero volts. */
  void (*set_pwm_duty)(void *user, float duty_a, float duty_b);
  /* Gate drivers on (true) or both half-bridges high-impedance (false). */
  void (*set_bridge_enabled)(void *user, bool enabled);
  /* Motor current [A], positive when the motor runs forward (A -> B). */
  float (*read_current_A)(void *user);
  /* DC-bus voltage [V]. */
  float (*read_bus_voltage_V)(void *user);
  /* Quadrature counter, free running, wrapping at 2^32 (a 16-bit timer must be
   * extended by the HAL). Returns false when the interface reports a fault
   * (e.g. a broken differential line). */
  bool (*read_encoder)(void *user, uint32_t *counts);
  /* Transmit one frame; returns false when the TX mailbox is full. */
  bool (*can_transmit)(void *user, const kiwi_can_frame_t *frame);
  /* Hardware fault line (open-drain, shared by the three amplifiers). */
  void (*set_fault_line)(void *user, bool asserted);
  /* Free-running microsecond time base, wrapping at 2^32. */
  uint32_t (*now_us)(void *user);
} kiwi_servo_hal_t;

/* Controller structure of the velocity loop (csv) and position loop (csp). */
typedef enum kiwi_servo_controller {
  KIWI_SERVO_CTRL_P = 0,
  KIWI_SERVO_CTRL_PI,
  KIWI_SERVO_CTRL_PD,
  KIWI_SERVO_CTRL_PID
} kiwi_servo_controller_t;

typedef struct kiwi_servo_pid_gains {
  kiwi_servo_controller_t type;
  float kp;  /* output unit per input unit */
  float ki;  /* output unit per (input unit * s) */
  float kd;  /* output unit per (input unit / s), on the measurement */
} kiwi_servo_pid_gains_t;

typedef struct kiwi_servo_config {
  uint8_t node_id;                 /* CANopen node id 1..127 */
  uint32_t pwm_rate_hz;            /* kiwi_servo_pwm_tick() call rate */
  uint32_t control_rate_hz;        /* kiwi_servo_control_tick() rate, 500..3000 */
  uint32_t heartbeat_period_ms;    /* 0x1017 at power-on, 0..65535; 0 = no heartbeat (boot-up is always sent) */
  uint32_t rpdo_timeout_ms;        /* watchdog while Operation enabled, 0 = off */
  uint8_t tpdo2_sync_divider;      /* TPDO2 on every n-th SYNC, 1..240 (0x1801 sub 2 at power-on) */
  uint32_t sdo_timeout_ms;         /* a segmented SDO transfer idle this long is aborted, 0 = never */
  uint32_t product_code;           /* 0x1018 sub 2 */
  uint32_t revision_number;        /* 0x1018 sub 3 */
  uint32_t serial_number;          /* 0x1018 sub 4 */

  /* Power stage and current loop */
  float current_kp_V_per_A;        /* current PI, proportional */
  float current_ki_V_per_As;       /* current PI, integral */
  float current_limit_A;           /* reference clamp */
  float overcurrent_trip_A;        /* |measured| above this latches a fault */
  float max_modulation;            /* |duty_a - duty_b| limit, 0..1 */
  bool bus_voltage_compensation;   /* divide by measured (true) or nominal V_bus */
  float nominal_bus_voltage_V;     /* gains are tuned at this bus voltage */
  float undervoltage_V;            /* fault below */
  float overvoltage_V;             /* fault above */
  float bus_voltage_hysteresis_V;  /* a voltage fault clears only this far inside */

  /* Encoder and velocity estimate */
  uint32_t encoder_counts_per_rev; /* quadrature increments per motor revolution */
  uint32_t encoder_max_step_inc;   /* larger |change| per control tick = encoder fault */
  float velocity_estimator_bandwidth_rad_s; /* tracking-loop estimator bandwidth */

  /* Velocity loop (rad/s -> A) */
  kiwi_servo_pid_gains_t velocity_gains;
  float velocity_ff_A_per_rad_s;   /* feed-forward of the velocity reference */
  float velocity_limit_rad_s;      /* reference clamp */
  float quick_stop_decel_rad_s2;   /* ramp of Quick stop active and of the fault reaction */
  /* csv: ramp from the present reference to each new target over the measured RPDO
   * period instead of stepping. A master that sends targets at 100 Hz to a 1 kHz loop
   * otherwise makes a staircase whose steps the PI answers with acceleration peaks of
   * several times the commanded mean (enough to slip a wheel). */
  bool interpolate_velocity_target;

  /* Fault reaction (CiA 402 Fault reaction active; 0x605E = 2, quick-stop ramp): a fault
   * in quick_stop_fault_mask keeps the power stage and ramps the wheel to standstill
   * before the bridge opens, so a robot whose other wheels brake is not left rolling on
   * this one. Any other fault (over-current, bus voltage) opens the bridge at once. */
  uint16_t quick_stop_fault_mask;  /* KIWI_FAULT_* bits; 0 = always open at once */
  /* Standstill is held this long after the ramp reaches zero, then the bridge opens: the
   * other wheels may still be braking, and their forces would otherwise roll this one. */
  uint32_t fault_reaction_hold_ms;
  /* After an encoder fault the ramp runs on the back-EMF speed w = (V - R*I - L*dI/dt) / kphi.
   * 0 for R or kphi = no such estimate: an encoder fault then opens the bridge at once. */
  float motor_resistance_ohm;
  float motor_kphi_V_s_per_rad;
  float motor_inductance_H;

  /* Force budget (RPDO3): torques in per mille of this rated torque (object 0x6076, at the
   * motor shaft) become currents I = permille / 1000 * rated / kphi, so a non-zero value
   * needs motor_kphi_V_s_per_rad > 0 (else ERR_CONFIG). 0 = no torque interface: RPDO3 is
   * ignored (counted in rpdo3_ignored). Default kphi * current_limit_A = 150 mNm, so
   * 1000 per mille is the current limit. */
  uint32_t rated_torque_mNm;

  /* Position loop (rad -> rad/s), csp only */
  kiwi_servo_pid_gains_t position_gains;
  uint32_t following_error_limit_inc; /* |target - actual| above this = fault */
} kiwi_servo_config_t;

/* PI/PID state of one loop. */
typedef struct kiwi_servo_pid_state {
  float integral;          /* integrator output, already multiplied by ki */
  float previous_measurement;
} kiwi_servo_pid_state_t;

/* One PDO's communication and mapping parameters (0x1400../0x1800.., 0x1600../0x1A00..). */
typedef struct kiwi_servo_pdo {
  uint32_t cob_id;                 /* sub 1: bit 31 = not valid, bits 0..10 the identifier */
  uint8_t transmission_type;       /* sub 2 */
  uint8_t count;                   /* mapping sub 0: entries in use */
  uint8_t bytes;                   /* DLC of the mapped objects */
  uint8_t sync_count;              /* TPDO: SYNCs since the last transmission */
  uint32_t map[KIWI_OD_PDO_MAX_ENTRIES];  /* 0xIIIISSLL */
  uint16_t row[KIWI_OD_PDO_MAX_ENTRIES];  /* table row of each entry in use */
} kiwi_servo_pdo_t;

/* SDO server: the segmented transfer in progress. */
typedef struct kiwi_servo_sdo {
  uint8_t state;                   /* 0 idle, 1 segmented download, 2 segmented upload */
  uint8_t toggle;                  /* toggle bit the next segment must carry */
  uint16_t index;
  uint8_t subindex;
  uint16_t row;                    /* table row */
  uint32_t size;                   /* download: indicated size (0 = none); upload: total */
  uint32_t offset;                 /* bytes transferred so far */
  uint8_t buffer[4];               /* download: data so far (writable objects are <= 4 bytes) */
  uint32_t last_us;                /* last request, for sdo_timeout_ms */
} kiwi_servo_sdo_t;

/* The whole amplifier. Treat as opaque; read it through the accessors. */
typedef struct kiwi_servo {
  bool initialised;
  kiwi_servo_config_t config;      /* running configuration (SDO writes gains, 0x1017 here) */
  kiwi_servo_config_t power_on_config; /* as passed to init: restored by NMT resets */
  kiwi_servo_hal_t hal;
  float control_dt_s;
  float pwm_dt_s;

  /* CANopen */
  uint8_t nmt_state;               /* kiwi_co_nmt_state_t */
  kiwi_co402_state_t drive_state;
  uint16_t last_controlword;
  int8_t mode_of_operation;
  uint32_t last_rpdo_us;
  uint32_t last_heartbeat_us;
  uint32_t tx_dropped;             /* frames the HAL refused */
  uint32_t cob_id_sync;            /* 0x1005 */
  uint32_t cob_id_emcy;            /* 0x1014, bit 31 = no EMCY */
  kiwi_servo_pdo_t pdo[KIWI_OD_RPDO_COUNT + KIWI_OD_TPDO_COUNT]; /* RPDO1..3, TPDO1..2 */
  kiwi_servo_sdo_t sdo;
  uint32_t error_history[KIWI_OD_ERROR_HISTORY]; /* 0x1003, newest first: code | fault bits << 16 */
  uint8_t error_count;
  uint16_t error_code;             /* 0x603F: last EMCY code, 0 after the fault reset */

  /* References */
  float target_velocity_rad_s;     /* from RPDO1 */
  int32_t target_velocity_mrad_s;  /* 0x60FF as received */
  int32_t velocity_offset_mrad_s;  /* 0x60B1 as received */
  int16_t torque_offset_permille;  /* 0x60B2 as received */
  uint16_t positive_torque_limit_permille; /* 0x60E0 */
  uint16_t negative_torque_limit_permille; /* 0x60E1 */
  int32_t target_position_inc;     /* from RPDO2 */
  float velocity_offset_rad_s;     /* from RPDO2 */
  float velocity_reference_rad_s;  /* after clamps / quick-stop ramp */
  float target_start_rad_s;        /* csv interpolation: reference when the target came */
  uint32_t target_received_us;     /* ... and when */
  uint16_t target_ticks;           /* control ticks since then */
  float target_period_s;           /* filtered RPDO1 period; 0 = unknown (no ramp) */

  /* Force budget from the last RPDO3, held only in Operation enabled (docs/can_protocol.md
   * RPDO3). Without one the velocity loop clamps to +-current_limit_A with no offset. */
  bool torque_budget_held;
  float torque_offset_A;           /* added to the velocity loop's output */
  float positive_current_limit_A;  /* demand <= this, already <= current_limit_A */
  float negative_current_limit_A;  /* demand >= -this, already <= current_limit_A */
  float current_per_permille_A;    /* rated torque / kphi / 1000 */
  /* The fault reaction's ramp after an encoder fault runs on the back-EMF estimate: its
   * clamp is +-the larger limit of the budget held when the fault latched (the wheel's
   * friction share), 0 = none held: +-current_limit_A. */
  float reaction_current_limit_A;
  uint32_t rpdo3_ignored;          /* RPDO3 frames dropped because rated_torque_mNm = 0 */

  /* Faults */
  uint16_t fault_bits;             /* latched KIWI_FAULT_* */
  bool encoder_cause_present;      /* jump or HAL error in the last control tick */
  bool rpdo_link_alive;            /* two RPDOs within the timeout */
  uint32_t reaction_hold_ticks;    /* Fault reaction active: ticks with the ramp at zero */

  /* Measurements */
  uint32_t encoder_last_counts;
  uint32_t position_inc;           /* accumulated, two's complement */
  float estimator_offset_rad;      /* estimated minus measured position */
  float velocity_estimate_rad_s;

  /* Loops */
  kiwi_servo_pid_state_t velocity_pid;
  kiwi_servo_pid_state_t position_pid;
  bool current_limit_active;

  /* Shared with kiwi_servo_pwm_tick (single words) */
  volatile bool power_enabled;     /* bridges may drive */
  volatile float current_reference_A;
  volatile bool overcurrent_tripped; /* set by the PWM tick, cleared by fault reset */
  volatile float current_measured_A;
  volatile float bus_voltage_V;    /* last sample, used by the current loop */
  volatile float bus_voltage_filtered_V; /* 1 ms low-pass, used for faults and TPDO2 */
  float current_integral_V;        /* current PI integrator, PWM tick only */
  float motor_voltage_command_V;   /* last commanded (a - b) * V_bus */
  float emf_previous_current_A;    /* PWM tick only */
  volatile float emf_velocity_rad_s; /* back-EMF speed, low-passed; written by the PWM tick */
} kiwi_servo_t;

/* Defaults for the reference motor of firmware/README.md. */
void kiwi_servo_default_config(kiwi_servo_config_t *config, uint8_t node_id);

/* Validate config, bind the HAL, put the power stage off, send the boot-up
 * heartbeat and enter NMT Pre-operational / CiA 402 Switch on disabled. */
kiwi_servo_status_t kiwi_servo_init(kiwi_servo_t *ctx, const kiwi_servo_config_t *config,
                                    const kiwi_servo_hal_t *hal);

/* CAN receive interrupt: NMT, SDO requests (Pre-operational and Operational), SYNC and the
 * RPDOs (Operational) for this node; others ignored. */
void kiwi_servo_on_can_frame(kiwi_servo_t *ctx, const kiwi_can_frame_t *frame);

/* Current loop, once per PWM period. */
void kiwi_servo_pwm_tick(kiwi_servo_t *ctx);

/* Velocity/position loop, faults, state machine timing, heartbeat. */
void kiwi_servo_control_tick(kiwi_servo_t *ctx);

/* Accessors (for the simulator, tests and a debug console). */
uint16_t kiwi_servo_statusword(const kiwi_servo_t *ctx);
kiwi_co402_state_t kiwi_servo_drive_state(const kiwi_servo_t *ctx);
uint8_t kiwi_servo_nmt_state(const kiwi_servo_t *ctx);
uint16_t kiwi_servo_fault_bits(const kiwi_servo_t *ctx);
uint8_t kiwi_servo_error_register(uint16_t fault_bits);
uint16_t kiwi_servo_emcy_code(uint16_t fault_bit);
int32_t kiwi_servo_position_inc(const kiwi_servo_t *ctx);
float kiwi_servo_velocity_rad_s(const kiwi_servo_t *ctx);
float kiwi_servo_current_reference_A(const kiwi_servo_t *ctx);

#ifdef __cplusplus
}
#endif

#endif /* KIWI_SERVO_KIWI_SERVO_H */

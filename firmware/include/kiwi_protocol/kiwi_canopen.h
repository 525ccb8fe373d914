/* CANopen (CiA 301 / CiA 402) subset spoken between the kiwi servo amplifiers
 * and the ROS node. Every frame of docs/can_protocol.md is encoded and decoded
 * here and nowhere else, so both ends cannot drift apart.
 *
 * Header-only, C99 and C++: static inline functions, no heap, no globals.
 * Encoders fill a kiwi_can_frame_t and return KIWI_CO_OK or a negative error;
 * decoders check flags, identifier and DLC before touching data and return a
 * negative KIWI_CO_ERR_* without writing *out when the frame is not theirs.
 * All multi-byte fields are little-endian, as in CANopen.
 *
 * Units on the wire (default PDO mapping, see docs/can_protocol.md; SDO frames: kiwi_sdo.h):
 *   position          int32, encoder increments (quadrature counts) at the motor
 *   target velocity   int32, mrad/s (0.001 rad/s) at the motor shaft
 *   actual velocity   int16, drad/s (0.1 rad/s) at the motor shaft, saturating
 *   current           int16, mA, saturating
 *   bus voltage       uint16, mV, saturating
 *   torque offset     int16, per mille of the rated torque 0x6076, motor shaft
 *   torque limits     uint16, per mille of the rated torque, magnitudes
 */
#ifndef KIWI_PROTOCOL_KIWI_CANOPEN_H
#define KIWI_PROTOCOL_KIWI_CANOPEN_H

#include <stdint.h>

#include "kiwi_protocol/can_frame.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- Return codes ------------------------------------------------------- */
enum {
  KIWI_CO_OK = 0,
  KIWI_CO_ERR_NULL = -1,  /* a pointer argument was NULL */
  KIWI_CO_ERR_FRAME = -2, /* extended, remote or error frame */
  KIWI_CO_ERR_ID = -3,    /* identifier is not this frame type / node */
  KIWI_CO_ERR_DLC = -4,   /* wrong number of data bytes */
  KIWI_CO_ERR_VALUE = -5  /* field out of range (node id, NMT command, ...) */
};

/* ---- COB-IDs (CiA 301 predefined connection set) ------------------------ */
enum {
  KIWI_CO_COB_NMT = 0x000u,
  KIWI_CO_COB_SYNC = 0x080u,
  KIWI_CO_COB_EMCY = 0x080u,      /* + node id */
  KIWI_CO_COB_TPDO1 = 0x180u,     /* + node id, amplifier -> node */
  KIWI_CO_COB_RPDO1 = 0x200u,     /* + node id, node -> amplifier */
  KIWI_CO_COB_TPDO2 = 0x280u,     /* + node id, amplifier -> node */
  KIWI_CO_COB_RPDO2 = 0x300u,     /* + node id, node -> amplifier */
  KIWI_CO_COB_RPDO3 = 0x400u,     /* + node id, node -> amplifier */
  KIWI_CO_COB_HEARTBEAT = 0x700u, /* + node id */
  KIWI_CO_FUNCTION_MASK = 0x780u, /* function code bits of an 11-bit COB-ID */
  KIWI_CO_NODE_MASK = 0x07Fu,
  KIWI_CO_NODE_ID_MIN = 1,
  KIWI_CO_NODE_ID_MAX = 127
};

/* ---- Data lengths of the fixed mapping ---------------------------------- */
enum {
  KIWI_CO_NMT_DLC = 2,
  KIWI_CO_HEARTBEAT_DLC = 1,
  KIWI_CO_EMCY_DLC = 8,
  KIWI_CO_RPDO1_DLC = 7,
  KIWI_CO_RPDO2_DLC = 8,
  KIWI_CO_RPDO3_DLC = 6,
  KIWI_CO_TPDO1_DLC = 8,
  KIWI_CO_TPDO2_DLC = 8
};

/* ---- Object dictionary indices of the default PDO contents (the whole dictionary
 *      is the amplifier's table, kiwi_servo/kiwi_od.h) --------------------------- */
enum {
  KIWI_CO_OD_ERROR_REGISTER = 0x1001,
  KIWI_CO_OD_FAULT_BITS = 0x2001, /* manufacturer: latched kiwi fault bits */
  KIWI_CO_OD_CURRENT_ACTUAL = 0x2002,      /* manufacturer: mA, INTEGER16 */
  KIWI_CO_OD_CURRENT_DEMAND = 0x2003,      /* manufacturer: mA, INTEGER16 */
  KIWI_CO_OD_VELOCITY_ACTUAL_DRAD_S = 0x2004, /* manufacturer: 0.1 rad/s, INTEGER16 (TPDO1) */
  KIWI_CO_OD_DC_LINK_VOLTAGE_MV16 = 0x2005,   /* manufacturer: mV, UNSIGNED16 (TPDO2) */
  KIWI_CO_OD_CONTROLWORD = 0x6040,
  KIWI_CO_OD_STATUSWORD = 0x6041,
  KIWI_CO_OD_MODES_OF_OPERATION = 0x6060,
  KIWI_CO_OD_POSITION_ACTUAL = 0x6064,
  KIWI_CO_OD_VELOCITY_ACTUAL = 0x606C,  /* CiA 402 INTEGER32, unit of 0x60FF (mrad/s here) */
  KIWI_CO_OD_DC_LINK_VOLTAGE = 0x6079,  /* CiA 402 UNSIGNED32, mV */
  KIWI_CO_OD_SUPPORTED_DRIVE_MODES = 0x6502,
  KIWI_CO_OD_TARGET_POSITION = 0x607A,
  KIWI_CO_OD_VELOCITY_OFFSET = 0x60B1,
  KIWI_CO_OD_TORQUE_OFFSET = 0x60B2,
  KIWI_CO_OD_RATED_TORQUE = 0x6076,
  KIWI_CO_OD_POSITIVE_TORQUE_LIMIT = 0x60E0,
  KIWI_CO_OD_NEGATIVE_TORQUE_LIMIT = 0x60E1,
  KIWI_CO_OD_TARGET_VELOCITY = 0x60FF
};

/* ---- Default PDO mapping (CiA 301 entries 0xIIIISSLL: index, subindex, bit length).
 *      The amplifier's dictionary (firmware/src/kiwi_od.c) uses these as its defaults and
 *      the master's commissioning checks a drive against them (kiwi profile). ---------- */
#define KIWI_CO_MAP_ENTRY(index, sub, bits) \
  ((uint32_t)(((uint32_t)(index) << 16) | ((uint32_t)(sub) << 8) | (uint32_t)(bits)))
#define KIWI_CO_MAP_RPDO1_1 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_CONTROLWORD, 0, 16)
#define KIWI_CO_MAP_RPDO1_2 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_TARGET_VELOCITY, 0, 32)
#define KIWI_CO_MAP_RPDO1_3 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_MODES_OF_OPERATION, 0, 8)
#define KIWI_CO_MAP_RPDO1_COUNT 3
#define KIWI_CO_MAP_RPDO2_1 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_TARGET_POSITION, 0, 32)
#define KIWI_CO_MAP_RPDO2_2 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_VELOCITY_OFFSET, 0, 32)
#define KIWI_CO_MAP_RPDO2_COUNT 2
#define KIWI_CO_MAP_RPDO3_1 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_TORQUE_OFFSET, 0, 16)
#define KIWI_CO_MAP_RPDO3_2 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_POSITIVE_TORQUE_LIMIT, 0, 16)
#define KIWI_CO_MAP_RPDO3_3 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_NEGATIVE_TORQUE_LIMIT, 0, 16)
#define KIWI_CO_MAP_RPDO3_COUNT 3
#define KIWI_CO_MAP_TPDO1_1 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_POSITION_ACTUAL, 0, 32)
#define KIWI_CO_MAP_TPDO1_2 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_VELOCITY_ACTUAL_DRAD_S, 0, 16)
#define KIWI_CO_MAP_TPDO1_3 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_STATUSWORD, 0, 16)
#define KIWI_CO_MAP_TPDO1_COUNT 3
#define KIWI_CO_MAP_TPDO2_1 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_CURRENT_ACTUAL, 0, 16)
#define KIWI_CO_MAP_TPDO2_2 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_DC_LINK_VOLTAGE_MV16, 0, 16)
#define KIWI_CO_MAP_TPDO2_3 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_FAULT_BITS, 0, 16)
#define KIWI_CO_MAP_TPDO2_4 KIWI_CO_MAP_ENTRY(KIWI_CO_OD_CURRENT_DEMAND, 0, 16)
#define KIWI_CO_MAP_TPDO2_COUNT 4

/* Modes of operation (0x6060) the amplifier accepts. */
enum {
  KIWI_CO_MODE_CSP = 8, /* cyclic synchronous position */
  KIWI_CO_MODE_CSV = 9  /* cyclic synchronous velocity */
};

/* ---- NMT ----------------------------------------------------------------- */
typedef enum kiwi_co_nmt_command {
  KIWI_CO_NMT_START = 0x01,
  KIWI_CO_NMT_STOP = 0x02,
  KIWI_CO_NMT_ENTER_PRE_OPERATIONAL = 0x80,
  KIWI_CO_NMT_RESET_NODE = 0x81,
  KIWI_CO_NMT_RESET_COMMUNICATION = 0x82
} kiwi_co_nmt_command_t;

/* NMT states as carried in the heartbeat byte. */
typedef enum kiwi_co_nmt_state {
  KIWI_CO_NMT_STATE_BOOTUP = 0x00, /* also "initialising" */
  KIWI_CO_NMT_STATE_STOPPED = 0x04,
  KIWI_CO_NMT_STATE_OPERATIONAL = 0x05,
  KIWI_CO_NMT_STATE_PRE_OPERATIONAL = 0x7F
} kiwi_co_nmt_state_t;

typedef struct kiwi_co_nmt {
  uint8_t command; /* kiwi_co_nmt_command_t */
  uint8_t node_id; /* 0 = all nodes */
} kiwi_co_nmt_t;

/* ---- EMCY ---------------------------------------------------------------- */
/* Error register (0x1001) bits. */
enum {
  KIWI_CO_ERR_REG_GENERIC = 1u << 0,
  KIWI_CO_ERR_REG_CURRENT = 1u << 1,
  KIWI_CO_ERR_REG_VOLTAGE = 1u << 2,
  KIWI_CO_ERR_REG_TEMPERATURE = 1u << 3,
  KIWI_CO_ERR_REG_COMMUNICATION = 1u << 4,
  KIWI_CO_ERR_REG_PROFILE = 1u << 5,
  KIWI_CO_ERR_REG_MANUFACTURER = 1u << 7
};

/* Latched kiwi fault bits (object 0x2001, EMCY bytes 3-4, TPDO2 bytes 4-5). */
enum {
  KIWI_FAULT_OVERCURRENT = 1u << 0,
  KIWI_FAULT_FOLLOWING_ERROR = 1u << 1,
  KIWI_FAULT_ENCODER = 1u << 2,
  KIWI_FAULT_CAN_TIMEOUT = 1u << 3,
  KIWI_FAULT_UNDERVOLTAGE = 1u << 4,
  KIWI_FAULT_OVERVOLTAGE = 1u << 5,
  KIWI_FAULT_ALL = 0x3Fu
};

/* EMCY error codes (CiA 301 / CiA 402 error code table). */
enum {
  KIWI_CO_EMCY_NO_ERROR = 0x0000,       /* sent when all faults are reset */
  KIWI_CO_EMCY_OVERCURRENT = 0x2310,    /* continuous over-current, output side */
  KIWI_CO_EMCY_OVERVOLTAGE = 0x3210,    /* DC link over-voltage */
  KIWI_CO_EMCY_UNDERVOLTAGE = 0x3220,   /* DC link under-voltage */
  KIWI_CO_EMCY_ENCODER = 0x7305,        /* incremental sensor 1 fault */
  KIWI_CO_EMCY_RPDO_TIMEOUT = 0x8250,   /* RPDO timeout */
  KIWI_CO_EMCY_FOLLOWING_ERROR = 0x8611 /* position following error */
};

typedef struct kiwi_co_emcy {
  uint16_t error_code;     /* KIWI_CO_EMCY_* */
  uint8_t error_register;  /* KIWI_CO_ERR_REG_* */
  uint16_t fault_bits;     /* KIWI_FAULT_* latched after this event */
} kiwi_co_emcy_t;

/* ---- PDO payloads -------------------------------------------------------- */
typedef struct kiwi_co_rpdo1 {
  uint16_t controlword;            /* 0x6040 */
  int32_t target_velocity_mrad_s;  /* 0x60FF, 0.001 rad/s at the motor shaft */
  int8_t mode_of_operation;        /* 0x6060, KIWI_CO_MODE_CSV or _CSP */
} kiwi_co_rpdo1_t;

typedef struct kiwi_co_rpdo2 {
  int32_t target_position_inc;     /* 0x607A, encoder increments */
  int32_t velocity_offset_mrad_s;  /* 0x60B1, feed-forward, 0.001 rad/s */
} kiwi_co_rpdo2_t;

/* Force budget of one wheel, every cycle (docs/can_protocol.md "RPDO3"). Torques
 * in per mille of the rated torque 0x6076 (CiA 402), at the motor shaft. The limits are
 * magnitudes: the current demand stays within [-negative, +positive] whatever the
 * velocity loop asks. */
typedef struct kiwi_co_rpdo3 {
  int16_t torque_offset_permille;           /* 0x60B2, feed-forward torque */
  uint16_t positive_torque_limit_permille;  /* 0x60E0 */
  uint16_t negative_torque_limit_permille;  /* 0x60E1 */
} kiwi_co_rpdo3_t;

typedef struct kiwi_co_tpdo1 {
  int32_t position_actual_inc;     /* 0x6064, encoder increments */
  int16_t velocity_actual_drad_s;  /* 0x2004, 0.1 rad/s at the motor shaft */
  uint16_t statusword;             /* 0x6041 */
} kiwi_co_tpdo1_t;

typedef struct kiwi_co_tpdo2 {
  int16_t current_actual_mA;       /* measured motor current */
  uint16_t bus_voltage_mV;         /* 0x2005 DC link voltage */
  uint16_t fault_bits;             /* 0x2001, KIWI_FAULT_* */
  int16_t current_demand_mA;       /* current loop reference */
} kiwi_co_tpdo2_t;

/* ---- Byte helpers -------------------------------------------------------- */
static inline void kiwi_co_put_u16(uint8_t *p, uint16_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)(v >> 8);
}

static inline void kiwi_co_put_u32(uint8_t *p, uint32_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)((v >> 8) & 0xFFu);
  p[2] = (uint8_t)((v >> 16) & 0xFFu);
  p[3] = (uint8_t)(v >> 24);
}

static inline uint16_t kiwi_co_get_u16(const uint8_t *p) {
  return (uint16_t)((uint16_t)p[0] | ((uint16_t)p[1] << 8));
}

static inline uint32_t kiwi_co_get_u32(const uint8_t *p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
         ((uint32_t)p[3] << 24);
}

/* Two's-complement reinterpretation without implementation-defined casts. */
static inline int16_t kiwi_co_u16_to_i16(uint16_t u) {
  return (u <= 0x7FFFu) ? (int16_t)u : (int16_t)(-(int32_t)(0xFFFFu - u) - 1);
}

static inline int32_t kiwi_co_u32_to_i32(uint32_t u) {
  return (u <= 0x7FFFFFFFu) ? (int32_t)u : (int32_t)(-(int32_t)(0xFFFFFFFFu - u) - 1);
}

/* Round to nearest and saturate: floats from the control loops to wire units. */
static inline int32_t kiwi_co_round_sat_i32(float x) {
  if (!(x == x)) return 0; /* NaN */
  if (x >= 2147483520.0f) return INT32_MAX; /* largest float below 2^31 */
  if (x <= -2147483648.0f) return INT32_MIN;
  return (int32_t)(x >= 0.0f ? x + 0.5f : x - 0.5f);
}

static inline int16_t kiwi_co_round_sat_i16(float x) {
  if (!(x == x)) return 0;
  if (x >= 32767.0f) return INT16_MAX;
  if (x <= -32768.0f) return INT16_MIN;
  return (int16_t)(x >= 0.0f ? x + 0.5f : x - 0.5f);
}

static inline uint16_t kiwi_co_round_sat_u16(float x) {
  if (!(x == x) || x <= 0.0f) return 0;
  if (x >= 65535.0f) return UINT16_MAX;
  return (uint16_t)(x + 0.5f);
}

static inline uint32_t kiwi_co_round_sat_u32(float x) {
  if (!(x == x) || x <= 0.0f) return 0;
  if (x >= 4294967040.0f) return UINT32_MAX; /* largest float below 2^32 */
  return (uint32_t)(x + 0.5f);
}

static inline int kiwi_co_node_id_valid(uint8_t node_id) {
  return node_id >= KIWI_CO_NODE_ID_MIN && node_id <= KIWI_CO_NODE_ID_MAX;
}

/* Common checks for a received frame: standard data frame, expected id, DLC. */
static inline int kiwi_co_check_rx(const kiwi_can_frame_t *f, uint32_t id, uint8_t dlc) {
  if (f == 0) return KIWI_CO_ERR_NULL;
  if (f->flags & (KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR | KIWI_CAN_FLAG_ERROR))
    return KIWI_CO_ERR_FRAME;
  if (f->id != id) return KIWI_CO_ERR_ID;
  if (f->dlc != dlc) return KIWI_CO_ERR_DLC;
  return KIWI_CO_OK;
}

static inline void kiwi_co_frame_init(kiwi_can_frame_t *f, uint32_t id, uint8_t dlc) {
  uint8_t i;
  f->id = id;
  f->dlc = dlc;
  f->flags = 0;
  for (i = 0; i < KIWI_CAN_MAX_DLC; ++i) f->data[i] = 0;
}

/* Function code (KIWI_CO_COB_*) and node id of a standard identifier, for
 * dispatching frames received from several amplifiers. */
static inline uint32_t kiwi_co_cob_function(uint32_t id) { return id & KIWI_CO_FUNCTION_MASK; }
static inline uint8_t kiwi_co_cob_node(uint32_t id) { return (uint8_t)(id & KIWI_CO_NODE_MASK); }

/* ---- NMT (0x000, master -> all) ------------------------------------------ */
static inline int kiwi_co_nmt_command_valid(uint8_t c) {
  return c == KIWI_CO_NMT_START || c == KIWI_CO_NMT_STOP ||
         c == KIWI_CO_NMT_ENTER_PRE_OPERATIONAL || c == KIWI_CO_NMT_RESET_NODE ||
         c == KIWI_CO_NMT_RESET_COMMUNICATION;
}

/* node_id 0 addresses all nodes. */
static inline int kiwi_co_nmt_encode(kiwi_can_frame_t *f, uint8_t command, uint8_t node_id) {
  if (f == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_nmt_command_valid(command) || node_id > KIWI_CO_NODE_ID_MAX)
    return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_NMT, KIWI_CO_NMT_DLC);
  f->data[0] = command;
  f->data[1] = node_id;
  return KIWI_CO_OK;
}

static inline int kiwi_co_nmt_decode(const kiwi_can_frame_t *f, kiwi_co_nmt_t *out) {
  int rc;
  if (out == 0) return KIWI_CO_ERR_NULL;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_NMT, KIWI_CO_NMT_DLC);
  if (rc != KIWI_CO_OK) return rc;
  if (!kiwi_co_nmt_command_valid(f->data[0]) || f->data[1] > KIWI_CO_NODE_ID_MAX)
    return KIWI_CO_ERR_VALUE;
  out->command = f->data[0];
  out->node_id = f->data[1];
  return KIWI_CO_OK;
}

/* NMT state after a command (CiA 301 figure "NMT slave states"). Reset node
 * and reset communication return BOOTUP: the caller performs the reset, sends
 * the boot-up heartbeat and then enters PRE_OPERATIONAL. */
static inline kiwi_co_nmt_state_t kiwi_co_nmt_next_state(kiwi_co_nmt_state_t s, uint8_t command) {
  switch (command) {
    case KIWI_CO_NMT_START: return KIWI_CO_NMT_STATE_OPERATIONAL;
    case KIWI_CO_NMT_STOP: return KIWI_CO_NMT_STATE_STOPPED;
    case KIWI_CO_NMT_ENTER_PRE_OPERATIONAL: return KIWI_CO_NMT_STATE_PRE_OPERATIONAL;
    case KIWI_CO_NMT_RESET_NODE:
    case KIWI_CO_NMT_RESET_COMMUNICATION: return KIWI_CO_NMT_STATE_BOOTUP;
    default: return s;
  }
}

/* ---- SYNC (0x080, master -> all): DLC 0, or DLC 1 with a counter 1..240 -- */
static inline int kiwi_co_sync_encode(kiwi_can_frame_t *f, uint8_t counter) {
  if (f == 0) return KIWI_CO_ERR_NULL;
  if (counter > 240) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_SYNC, counter == 0 ? 0 : 1);
  f->data[0] = counter;
  return KIWI_CO_OK;
}

/* *counter_out is 0 for a SYNC without counter. counter_out may be NULL. */
static inline int kiwi_co_sync_decode(const kiwi_can_frame_t *f, uint8_t *counter_out) {
  int rc;
  if (f == 0) return KIWI_CO_ERR_NULL;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_SYNC, f->dlc);
  if (rc != KIWI_CO_OK) return rc;
  if (f->dlc > 1) return KIWI_CO_ERR_DLC;
  if (f->dlc == 1 && (f->data[0] == 0 || f->data[0] > 240)) return KIWI_CO_ERR_VALUE;
  if (counter_out) *counter_out = f->dlc == 1 ? f->data[0] : 0;
  return KIWI_CO_OK;
}

/* ---- Heartbeat (0x700 + node, amplifier -> node) -------------------------- */
static inline int kiwi_co_nmt_state_valid(uint8_t s) {
  return s == KIWI_CO_NMT_STATE_BOOTUP || s == KIWI_CO_NMT_STATE_STOPPED ||
         s == KIWI_CO_NMT_STATE_OPERATIONAL || s == KIWI_CO_NMT_STATE_PRE_OPERATIONAL;
}

static inline int kiwi_co_heartbeat_encode(kiwi_can_frame_t *f, uint8_t node_id, uint8_t state) {
  if (f == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id) || !kiwi_co_nmt_state_valid(state)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_HEARTBEAT + node_id, KIWI_CO_HEARTBEAT_DLC);
  f->data[0] = state;
  return KIWI_CO_OK;
}

static inline int kiwi_co_heartbeat_decode(const kiwi_can_frame_t *f, uint8_t node_id,
                                           uint8_t *state_out) {
  int rc;
  if (state_out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_HEARTBEAT + node_id, KIWI_CO_HEARTBEAT_DLC);
  if (rc != KIWI_CO_OK) return rc;
  /* bit 7 is the node-guarding toggle bit, never set in a heartbeat */
  if (!kiwi_co_nmt_state_valid(f->data[0])) return KIWI_CO_ERR_VALUE;
  *state_out = f->data[0];
  return KIWI_CO_OK;
}

/* ---- EMCY (0x080 + node, amplifier -> node) ------------------------------- */
static inline int kiwi_co_emcy_encode(kiwi_can_frame_t *f, uint8_t node_id, const kiwi_co_emcy_t *e) {
  if (f == 0 || e == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_EMCY + node_id, KIWI_CO_EMCY_DLC);
  kiwi_co_put_u16(&f->data[0], e->error_code);
  f->data[2] = e->error_register;
  kiwi_co_put_u16(&f->data[3], e->fault_bits);
  return KIWI_CO_OK; /* bytes 5..7 reserved, 0 */
}

static inline int kiwi_co_emcy_decode(const kiwi_can_frame_t *f, uint8_t node_id, kiwi_co_emcy_t *out) {
  int rc;
  if (out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_EMCY + node_id, KIWI_CO_EMCY_DLC);
  if (rc != KIWI_CO_OK) return rc;
  out->error_code = kiwi_co_get_u16(&f->data[0]);
  out->error_register = f->data[2];
  out->fault_bits = kiwi_co_get_u16(&f->data[3]);
  return KIWI_CO_OK;
}

/* ---- RPDO1 (0x200 + node, node -> amplifier, cyclic) ---------------------- */
static inline int kiwi_co_rpdo1_encode(kiwi_can_frame_t *f, uint8_t node_id, const kiwi_co_rpdo1_t *p) {
  if (f == 0 || p == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_RPDO1 + node_id, KIWI_CO_RPDO1_DLC);
  kiwi_co_put_u16(&f->data[0], p->controlword);
  kiwi_co_put_u32(&f->data[2], (uint32_t)p->target_velocity_mrad_s);
  f->data[6] = (uint8_t)p->mode_of_operation;
  return KIWI_CO_OK;
}

static inline int kiwi_co_rpdo1_decode(const kiwi_can_frame_t *f, uint8_t node_id, kiwi_co_rpdo1_t *out) {
  int rc;
  if (out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_RPDO1 + node_id, KIWI_CO_RPDO1_DLC);
  if (rc != KIWI_CO_OK) return rc;
  out->controlword = kiwi_co_get_u16(&f->data[0]);
  out->target_velocity_mrad_s = kiwi_co_u32_to_i32(kiwi_co_get_u32(&f->data[2]));
  out->mode_of_operation = (int8_t)(f->data[6] <= 127 ? (int)f->data[6] : (int)f->data[6] - 256);
  return KIWI_CO_OK;
}

/* ---- RPDO2 (0x300 + node, node -> amplifier, cyclic, CSP only) ------------ */
static inline int kiwi_co_rpdo2_encode(kiwi_can_frame_t *f, uint8_t node_id, const kiwi_co_rpdo2_t *p) {
  if (f == 0 || p == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_RPDO2 + node_id, KIWI_CO_RPDO2_DLC);
  kiwi_co_put_u32(&f->data[0], (uint32_t)p->target_position_inc);
  kiwi_co_put_u32(&f->data[4], (uint32_t)p->velocity_offset_mrad_s);
  return KIWI_CO_OK;
}

static inline int kiwi_co_rpdo2_decode(const kiwi_can_frame_t *f, uint8_t node_id, kiwi_co_rpdo2_t *out) {
  int rc;
  if (out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_RPDO2 + node_id, KIWI_CO_RPDO2_DLC);
  if (rc != KIWI_CO_OK) return rc;
  out->target_position_inc = kiwi_co_u32_to_i32(kiwi_co_get_u32(&f->data[0]));
  out->velocity_offset_mrad_s = kiwi_co_u32_to_i32(kiwi_co_get_u32(&f->data[4]));
  return KIWI_CO_OK;
}

/* ---- RPDO3 (0x400 + node, node -> amplifier, cyclic, force budget) ------- */
static inline int kiwi_co_rpdo3_encode(kiwi_can_frame_t *f, uint8_t node_id, const kiwi_co_rpdo3_t *p) {
  if (f == 0 || p == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_RPDO3 + node_id, KIWI_CO_RPDO3_DLC);
  kiwi_co_put_u16(&f->data[0], (uint16_t)p->torque_offset_permille);
  kiwi_co_put_u16(&f->data[2], p->positive_torque_limit_permille);
  kiwi_co_put_u16(&f->data[4], p->negative_torque_limit_permille);
  return KIWI_CO_OK;
}

static inline int kiwi_co_rpdo3_decode(const kiwi_can_frame_t *f, uint8_t node_id, kiwi_co_rpdo3_t *out) {
  int rc;
  uint16_t offset;
  if (out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_RPDO3 + node_id, KIWI_CO_RPDO3_DLC);
  if (rc != KIWI_CO_OK) return rc;
  offset = kiwi_co_get_u16(&f->data[0]);
  out->torque_offset_permille = kiwi_co_u16_to_i16(offset);
  out->positive_torque_limit_permille = kiwi_co_get_u16(&f->data[2]);
  out->negative_torque_limit_permille = kiwi_co_get_u16(&f->data[4]);
  return KIWI_CO_OK;
}

/* ---- TPDO1 (0x180 + node, amplifier -> node, on every SYNC) --------------- */
static inline int kiwi_co_tpdo1_encode(kiwi_can_frame_t *f, uint8_t node_id, const kiwi_co_tpdo1_t *p) {
  if (f == 0 || p == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_TPDO1 + node_id, KIWI_CO_TPDO1_DLC);
  kiwi_co_put_u32(&f->data[0], (uint32_t)p->position_actual_inc);
  kiwi_co_put_u16(&f->data[4], (uint16_t)p->velocity_actual_drad_s);
  kiwi_co_put_u16(&f->data[6], p->statusword);
  return KIWI_CO_OK;
}

static inline int kiwi_co_tpdo1_decode(const kiwi_can_frame_t *f, uint8_t node_id, kiwi_co_tpdo1_t *out) {
  int rc;
  if (out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_TPDO1 + node_id, KIWI_CO_TPDO1_DLC);
  if (rc != KIWI_CO_OK) return rc;
  out->position_actual_inc = kiwi_co_u32_to_i32(kiwi_co_get_u32(&f->data[0]));
  out->velocity_actual_drad_s = kiwi_co_u16_to_i16(kiwi_co_get_u16(&f->data[4]));
  out->statusword = kiwi_co_get_u16(&f->data[6]);
  return KIWI_CO_OK;
}

/* ---- TPDO2 (0x280 + node, amplifier -> node, every n-th SYNC) ------------- */
static inline int kiwi_co_tpdo2_encode(kiwi_can_frame_t *f, uint8_t node_id, const kiwi_co_tpdo2_t *p) {
  if (f == 0 || p == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, KIWI_CO_COB_TPDO2 + node_id, KIWI_CO_TPDO2_DLC);
  kiwi_co_put_u16(&f->data[0], (uint16_t)p->current_actual_mA);
  kiwi_co_put_u16(&f->data[2], p->bus_voltage_mV);
  kiwi_co_put_u16(&f->data[4], p->fault_bits);
  kiwi_co_put_u16(&f->data[6], (uint16_t)p->current_demand_mA);
  return KIWI_CO_OK;
}

static inline int kiwi_co_tpdo2_decode(const kiwi_can_frame_t *f, uint8_t node_id, kiwi_co_tpdo2_t *out) {
  int rc;
  if (out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_CO_COB_TPDO2 + node_id, KIWI_CO_TPDO2_DLC);
  if (rc != KIWI_CO_OK) return rc;
  out->current_actual_mA = kiwi_co_u16_to_i16(kiwi_co_get_u16(&f->data[0]));
  out->bus_voltage_mV = kiwi_co_get_u16(&f->data[2]);
  out->fault_bits = kiwi_co_get_u16(&f->data[4]);
  out->current_demand_mA = kiwi_co_u16_to_i16(kiwi_co_get_u16(&f->data[6]));
  return KIWI_CO_OK;
}

/* ---- CiA 402 drive state machine ------------------------------------------ */
typedef enum kiwi_co402_state {
  KIWI_CO402_NOT_READY_TO_SWITCH_ON = 0,
  KIWI_CO402_SWITCH_ON_DISABLED,
  KIWI_CO402_READY_TO_SWITCH_ON,
  KIWI_CO402_SWITCHED_ON,
  KIWI_CO402_OPERATION_ENABLED,
  KIWI_CO402_QUICK_STOP_ACTIVE,
  KIWI_CO402_FAULT_REACTION_ACTIVE,
  KIWI_CO402_FAULT
} kiwi_co402_state_t;

typedef enum kiwi_co402_command {
  KIWI_CO402_CMD_NONE = 0,
  KIWI_CO402_CMD_SHUTDOWN,
  KIWI_CO402_CMD_SWITCH_ON,        /* also "disable operation" from Operation enabled */
  KIWI_CO402_CMD_ENABLE_OPERATION, /* "switch on + enable operation" */
  KIWI_CO402_CMD_DISABLE_VOLTAGE,
  KIWI_CO402_CMD_QUICK_STOP,
  KIWI_CO402_CMD_FAULT_RESET       /* bit 7 set; the caller acts on the rising edge */
} kiwi_co402_command_t;

/* Controlword (0x6040) bits. */
enum {
  KIWI_CW_SWITCH_ON = 1u << 0,
  KIWI_CW_ENABLE_VOLTAGE = 1u << 1,
  KIWI_CW_QUICK_STOP = 1u << 2, /* active low: 0 = quick stop */
  KIWI_CW_ENABLE_OPERATION = 1u << 3,
  KIWI_CW_FAULT_RESET = 1u << 7,
  /* Canonical command values a master sends. */
  KIWI_CW_CMD_SHUTDOWN = 0x0006u,
  KIWI_CW_CMD_SWITCH_ON = 0x0007u,
  KIWI_CW_CMD_ENABLE_OPERATION = 0x000Fu,
  KIWI_CW_CMD_DISABLE_OPERATION = 0x0007u,
  KIWI_CW_CMD_DISABLE_VOLTAGE = 0x0000u,
  KIWI_CW_CMD_QUICK_STOP = 0x0002u,
  KIWI_CW_CMD_FAULT_RESET = 0x0080u
};

/* Statusword (0x6041) bits. */
enum {
  KIWI_SW_READY_TO_SWITCH_ON = 1u << 0,
  KIWI_SW_SWITCHED_ON = 1u << 1,
  KIWI_SW_OPERATION_ENABLED = 1u << 2,
  KIWI_SW_FAULT = 1u << 3,
  KIWI_SW_VOLTAGE_ENABLED = 1u << 4,
  KIWI_SW_QUICK_STOP = 1u << 5, /* 0 = quick stop active */
  KIWI_SW_SWITCH_ON_DISABLED = 1u << 6,
  KIWI_SW_WARNING = 1u << 7,
  KIWI_SW_REMOTE = 1u << 9,
  KIWI_SW_TARGET_REACHED = 1u << 10,
  KIWI_SW_INTERNAL_LIMIT = 1u << 11,  /* current limit active */
  KIWI_SW_FOLLOWS_TARGET = 1u << 12,  /* csv/csp: drive follows the command value */
  KIWI_SW_FOLLOWING_ERROR = 1u << 13, /* csp: following error */
  KIWI_SW_STATE_MASK = 0x006Fu
};

static inline kiwi_co402_command_t kiwi_co402_command_from_controlword(uint16_t cw) {
  if (cw & KIWI_CW_FAULT_RESET) return KIWI_CO402_CMD_FAULT_RESET;
  if ((cw & 0x02u) == 0x00u) return KIWI_CO402_CMD_DISABLE_VOLTAGE;
  if ((cw & 0x06u) == 0x02u) return KIWI_CO402_CMD_QUICK_STOP;
  if ((cw & 0x07u) == 0x06u) return KIWI_CO402_CMD_SHUTDOWN;
  if ((cw & 0x0Fu) == 0x07u) return KIWI_CO402_CMD_SWITCH_ON;
  return KIWI_CO402_CMD_ENABLE_OPERATION; /* 0xxx 1111 */
}

/* Transitions 2..12, 15, 16 of CiA 402; commands not allowed in a state are
 * ignored (state unchanged). Quick stop option code 6: stay in Quick stop
 * active after the stop, leave by Enable operation (16) or Disable voltage (12).
 * FAULT_RESET returns Switch on disabled from Fault; the caller only applies it
 * on a rising edge of bit 7 and when every fault cause is gone. Transitions
 * 0/1 (boot) and 13/14 (fault) are made by the drive, not by commands. */
static inline kiwi_co402_state_t kiwi_co402_next_state(kiwi_co402_state_t s, kiwi_co402_command_t c) {
  switch (s) {
    case KIWI_CO402_SWITCH_ON_DISABLED:
      if (c == KIWI_CO402_CMD_SHUTDOWN) return KIWI_CO402_READY_TO_SWITCH_ON; /* 2 */
      break;
    case KIWI_CO402_READY_TO_SWITCH_ON:
      if (c == KIWI_CO402_CMD_SWITCH_ON) return KIWI_CO402_SWITCHED_ON;       /* 3 */
      if (c == KIWI_CO402_CMD_ENABLE_OPERATION) return KIWI_CO402_OPERATION_ENABLED; /* 3+4 */
      if (c == KIWI_CO402_CMD_DISABLE_VOLTAGE || c == KIWI_CO402_CMD_QUICK_STOP)
        return KIWI_CO402_SWITCH_ON_DISABLED;                                  /* 7 */
      break;
    case KIWI_CO402_SWITCHED_ON:
      if (c == KIWI_CO402_CMD_ENABLE_OPERATION) return KIWI_CO402_OPERATION_ENABLED; /* 4 */
      if (c == KIWI_CO402_CMD_SHUTDOWN) return KIWI_CO402_READY_TO_SWITCH_ON;  /* 6 */
      if (c == KIWI_CO402_CMD_DISABLE_VOLTAGE || c == KIWI_CO402_CMD_QUICK_STOP)
        return KIWI_CO402_SWITCH_ON_DISABLED;                                  /* 10 */
      break;
    case KIWI_CO402_OPERATION_ENABLED:
      if (c == KIWI_CO402_CMD_SWITCH_ON) return KIWI_CO402_SWITCHED_ON;       /* 5 */
      if (c == KIWI_CO402_CMD_SHUTDOWN) return KIWI_CO402_READY_TO_SWITCH_ON;  /* 8 */
      if (c == KIWI_CO402_CMD_DISABLE_VOLTAGE) return KIWI_CO402_SWITCH_ON_DISABLED; /* 9 */
      if (c == KIWI_CO402_CMD_QUICK_STOP) return KIWI_CO402_QUICK_STOP_ACTIVE; /* 11 */
      break;
    case KIWI_CO402_QUICK_STOP_ACTIVE:
      if (c == KIWI_CO402_CMD_ENABLE_OPERATION) return KIWI_CO402_OPERATION_ENABLED; /* 16 */
      if (c == KIWI_CO402_CMD_DISABLE_VOLTAGE) return KIWI_CO402_SWITCH_ON_DISABLED; /* 12 */
      break;
    case KIWI_CO402_FAULT:
      if (c == KIWI_CO402_CMD_FAULT_RESET) return KIWI_CO402_SWITCH_ON_DISABLED; /* 15 */
      break;
    case KIWI_CO402_NOT_READY_TO_SWITCH_ON:
    case KIWI_CO402_FAULT_REACTION_ACTIVE:
    default:
      break;
  }
  return s;
}

/* State bits of the statusword; the drive ORs in the other KIWI_SW_* flags. */
static inline uint16_t kiwi_co402_statusword_state_bits(kiwi_co402_state_t s) {
  switch (s) {
    case KIWI_CO402_SWITCH_ON_DISABLED: return 0x0040u;
    case KIWI_CO402_READY_TO_SWITCH_ON: return 0x0021u;
    case KIWI_CO402_SWITCHED_ON: return 0x0023u;
    case KIWI_CO402_OPERATION_ENABLED: return 0x0027u;
    case KIWI_CO402_QUICK_STOP_ACTIVE: return 0x0007u;
    case KIWI_CO402_FAULT_REACTION_ACTIVE: return 0x000Fu;
    case KIWI_CO402_FAULT: return 0x0008u;
    case KIWI_CO402_NOT_READY_TO_SWITCH_ON:
    default: return 0x0000u;
  }
}

/* Decode the drive state from a statusword (CiA 402 table "state coding"). */
static inline kiwi_co402_state_t kiwi_co402_state_from_statusword(uint16_t sw) {
  if ((sw & 0x4Fu) == 0x00u) return KIWI_CO402_NOT_READY_TO_SWITCH_ON;
  if ((sw & 0x4Fu) == 0x40u) return KIWI_CO402_SWITCH_ON_DISABLED;
  if ((sw & 0x6Fu) == 0x21u) return KIWI_CO402_READY_TO_SWITCH_ON;
  if ((sw & 0x6Fu) == 0x23u) return KIWI_CO402_SWITCHED_ON;
  if ((sw & 0x6Fu) == 0x27u) return KIWI_CO402_OPERATION_ENABLED;
  if ((sw & 0x6Fu) == 0x07u) return KIWI_CO402_QUICK_STOP_ACTIVE;
  if ((sw & 0x4Fu) == 0x0Fu) return KIWI_CO402_FAULT_REACTION_ACTIVE;
  if ((sw & 0x4Fu) == 0x08u) return KIWI_CO402_FAULT;
  return KIWI_CO402_NOT_READY_TO_SWITCH_ON; /* undefined coding */
}

#ifdef __cplusplus
}
#endif

#endif /* KIWI_PROTOCOL_KIWI_CANOPEN_H */

/* The amplifier's CANopen object dictionary: one const table (src/kiwi_od.c) that the SDO
 * server, the table-driven PDOs, the EDS generator (tools/kiwi_servo_eds.cpp) and the
 * documentation's table all read. A row is one (index, subindex); the value itself lives
 * in the amplifier's context (kiwi_servo_t), reached through the row's `var` id by the
 * get/set functions of src/kiwi_servo.c: no value is stored in the table or in globals.
 *
 * C99, const data only. */
#ifndef KIWI_SERVO_KIWI_OD_H
#define KIWI_SERVO_KIWI_OD_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* CiA 301 data types (the EDS DataType numbers). */
enum {
  KIWI_OD_TYPE_BOOLEAN = 0x0001,
  KIWI_OD_TYPE_INTEGER8 = 0x0002,
  KIWI_OD_TYPE_INTEGER16 = 0x0003,
  KIWI_OD_TYPE_INTEGER32 = 0x0004,
  KIWI_OD_TYPE_UNSIGNED8 = 0x0005,
  KIWI_OD_TYPE_UNSIGNED16 = 0x0006,
  KIWI_OD_TYPE_UNSIGNED32 = 0x0007,
  KIWI_OD_TYPE_REAL32 = 0x0008,
  KIWI_OD_TYPE_VISIBLE_STRING = 0x0009
};

/* Access (EDS AccessType ro, wo, rw, const). */
enum {
  KIWI_OD_RO = 0,
  KIWI_OD_WO = 1,
  KIWI_OD_RW = 2,
  KIWI_OD_CONST = 3
};

/* Object codes (EDS ObjectType) of an index. */
enum {
  KIWI_OD_OBJECT_VAR = 0x7,
  KIWI_OD_OBJECT_ARRAY = 0x8,
  KIWI_OD_OBJECT_RECORD = 0x9
};

/* Row flags. */
enum {
  KIWI_OD_FLAG_RPDO = 1u << 0,        /* may be mapped into an RPDO (written by it) */
  KIWI_OD_FLAG_TPDO = 1u << 1,        /* may be mapped into a TPDO (read by it) */
  KIWI_OD_FLAG_RANGE = 1u << 2,       /* writes outside [low, high] abort 0x06090030 */
  KIWI_OD_FLAG_PREOP = 1u << 3,       /* written only in NMT Pre-operational (PDO configuration) */
  KIWI_OD_FLAG_OPERATIONAL = 1u << 4, /* written only in NMT Operational (drive commands) */
  KIWI_OD_FLAG_NODE_ID = 1u << 5      /* default is default_value + node id ($NODEID in the EDS) */
};

/* Where a value lives: the get/set functions of src/kiwi_servo.c switch on these. */
typedef enum kiwi_od_var {
  KIWI_OD_VAR_CONST = 0,       /* the row's default_value / text, never changes */
  KIWI_OD_VAR_ERROR_REGISTER,
  KIWI_OD_VAR_ERROR_COUNT,     /* 0x1003 sub 0; writing 0 clears the history */
  KIWI_OD_VAR_ERROR_FIELD,     /* 0x1003 sub 1..: newest first */
  KIWI_OD_VAR_COB_SYNC,
  KIWI_OD_VAR_COB_EMCY,
  KIWI_OD_VAR_HEARTBEAT_MS,
  KIWI_OD_VAR_PRODUCT_CODE,
  KIWI_OD_VAR_REVISION,
  KIWI_OD_VAR_SERIAL,
  KIWI_OD_VAR_PDO_COB_ID,      /* 0x1400.. / 0x1800.. sub 1 */
  KIWI_OD_VAR_PDO_TRANSMISSION,/* sub 2 */
  KIWI_OD_VAR_PDO_MAP_COUNT,   /* 0x1600.. / 0x1A00.. sub 0 */
  KIWI_OD_VAR_PDO_MAP_ENTRY,   /* sub 1..8 */
  KIWI_OD_VAR_RESTORE_PDO,     /* 0x2100, write "load" */
  KIWI_OD_VAR_FAULT_BITS,
  KIWI_OD_VAR_CURRENT_ACTUAL,
  KIWI_OD_VAR_CURRENT_DEMAND,
  KIWI_OD_VAR_VELOCITY_GAINS,  /* 0x2010 sub 1 type, 2 kp, 3 ki, 4 kd */
  KIWI_OD_VAR_POSITION_GAINS,  /* 0x2011 */
  KIWI_OD_VAR_CURRENT_GAINS,   /* 0x2012 sub 1 kp, 2 ki */
  KIWI_OD_VAR_ERROR_CODE,
  KIWI_OD_VAR_CONTROLWORD,
  KIWI_OD_VAR_STATUSWORD,
  KIWI_OD_VAR_MODE,
  KIWI_OD_VAR_MODE_DISPLAY,
  KIWI_OD_VAR_POSITION_ACTUAL,
  KIWI_OD_VAR_VELOCITY_ACTUAL,  /* 0x606C, mrad/s (the unit of 0x60FF) */
  KIWI_OD_VAR_RATED_TORQUE,
  KIWI_OD_VAR_DC_LINK_VOLTAGE,
  KIWI_OD_VAR_TARGET_POSITION,
  KIWI_OD_VAR_VELOCITY_OFFSET,
  KIWI_OD_VAR_TORQUE_OFFSET,
  KIWI_OD_VAR_POSITIVE_TORQUE_LIMIT,
  KIWI_OD_VAR_NEGATIVE_TORQUE_LIMIT,
  KIWI_OD_VAR_TARGET_VELOCITY,
  KIWI_OD_VAR_VELOCITY_ACTUAL_DRAD_S, /* 0x2004: 0x606C in 0.1 rad/s, 16 bits */
  KIWI_OD_VAR_DC_LINK_VOLTAGE_MV16    /* 0x2005: 0x6079 in 16 bits */
} kiwi_od_var_t;

typedef struct kiwi_od_entry {
  uint16_t index;
  uint8_t subindex;
  uint8_t object_type;   /* KIWI_OD_OBJECT_* of the whole index */
  uint16_t data_type;    /* KIWI_OD_TYPE_* */
  uint8_t access;        /* KIWI_OD_RO / WO / RW / CONST */
  uint8_t flags;         /* KIWI_OD_FLAG_* */
  uint8_t var;           /* kiwi_od_var_t */
  uint8_t instance;      /* which PDO (0..) or history slot the var means */
  uint32_t default_value;/* raw bits: two's complement, IEEE 754 for REAL32 */
  int32_t low, high;     /* accepted range of a write with KIWI_OD_FLAG_RANGE */
  const char *name;      /* EDS ParameterName; for sub 0 of an array/record also the object's */
  const char *text;      /* VISIBLE_STRING value, else NULL */
} kiwi_od_entry_t;

/* PDOs of the amplifier: RPDO1..3 (0x1400..0x1402 / 0x1600..0x1602), TPDO1..2
 * (0x1800..0x1801 / 0x1A00..0x1A01), at most 8 mapped objects of at most 64 bits. */
enum {
  KIWI_OD_RPDO_COUNT = 3,
  KIWI_OD_TPDO_COUNT = 2,
  KIWI_OD_PDO_MAX_ENTRIES = 8,
  KIWI_OD_PDO_MAX_BITS = 64,
  KIWI_OD_ERROR_HISTORY = 8,         /* 0x1003 depth */
  KIWI_OD_VENDOR_ID = 0x4B495749,    /* "KIWI": private, not a CiA-assigned vendor id */
  KIWI_OD_DEVICE_TYPE = 0x00020192,  /* CiA 402 (0x192), servo drive (0x02) */
  KIWI_OD_SUPPORTED_MODES = 0x180,   /* 0x6502: bit 7 csp, bit 8 csv */
  KIWI_OD_RESTORE_SIGNATURE = 0x64616F6C /* "load", CiA 301 0x1011 */
};

/* The table, sorted by index then subindex. */
const kiwi_od_entry_t *kiwi_od_table(uint16_t *count);
/* Row of (index, subindex), or NULL. *index_exists (may be NULL) tells "no such index"
 * (abort 0x06020000) from "no such subindex" (0x06090011). */
const kiwi_od_entry_t *kiwi_od_find(uint16_t index, uint8_t subindex, int *index_exists);
/* Bytes of a value of this type (strings: 0, their length is the text's). */
uint8_t kiwi_od_type_size(uint16_t data_type);

#ifdef __cplusplus
}
#endif

#endif /* KIWI_SERVO_KIWI_OD_H */

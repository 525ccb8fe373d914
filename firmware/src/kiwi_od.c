/* The amplifier's object dictionary (include/kiwi_servo/kiwi_od.h): the one const table the
 * SDO server, the PDOs, the EDS file (firmware/kiwi_servo.eds) and the documentation's
 * table come from. Defaults are those of kiwi_servo_default_config() (test
 * ObjectDictionary.DefaultsMatchAFreshAmplifier uploads each one). Sorted by index and
 * subindex (kiwi_od_find relies on it; test ObjectDictionary.TableIsSorted). */
#include "kiwi_servo/kiwi_od.h"

#include "kiwi_protocol/kiwi_canopen.h"

#include <stddef.h>

#define T_B KIWI_OD_TYPE_BOOLEAN
#define T_I8 KIWI_OD_TYPE_INTEGER8
#define T_I16 KIWI_OD_TYPE_INTEGER16
#define T_I32 KIWI_OD_TYPE_INTEGER32
#define T_U8 KIWI_OD_TYPE_UNSIGNED8
#define T_U16 KIWI_OD_TYPE_UNSIGNED16
#define T_U32 KIWI_OD_TYPE_UNSIGNED32
#define T_F32 KIWI_OD_TYPE_REAL32
#define T_STR KIWI_OD_TYPE_VISIBLE_STRING
#define VAR KIWI_OD_OBJECT_VAR
#define ARR KIWI_OD_OBJECT_ARRAY
#define REC KIWI_OD_OBJECT_RECORD
#define RPDO KIWI_OD_FLAG_RPDO
#define TPDO KIWI_OD_FLAG_TPDO
#define RANGE KIWI_OD_FLAG_RANGE
#define PREOP KIWI_OD_FLAG_PREOP
#define OPER KIWI_OD_FLAG_OPERATIONAL
#define NODE KIWI_OD_FLAG_NODE_ID
#define V(x) KIWI_OD_VAR_##x

#define ROW(index, sub, object, type, access, flags, var, instance, def, low, high, name) \
  {index, sub, object, type, access, flags, var, instance, def, low, high, name, NULL}
#define STR(index, name, text) \
  {index, 0, VAR, T_STR, KIWI_OD_CONST, 0, V(CONST), 0, 0, 0, 0, name, text}
/* A constant "highest subindex" of an array or record. */
#define SUB0(index, object, n, name) \
  ROW(index, 0, object, T_U8, KIWI_OD_CONST, 0, V(CONST), 0, n, 0, 0, name)

/* PDO communication parameter: COB-ID (bit 31 = not valid) and transmission type. */
#define PDO_COMM(index, instance, cob, type_low, type_high, type_default, name)                           \
  SUB0(index, REC, 2, name),                                                                              \
  ROW(index, 1, REC, T_U32, KIWI_OD_RW, PREOP | NODE, V(PDO_COB_ID), instance, cob, 0, 0, "COB-ID"),     \
  ROW(index, 2, REC, T_U8, KIWI_OD_RW, PREOP | RANGE, V(PDO_TRANSMISSION), instance, type_default,       \
      type_low, type_high, "Transmission type")

#define MAP_ENTRY(index, sub, instance, def) \
  ROW(index, sub, REC, T_U32, KIWI_OD_RW, PREOP, V(PDO_MAP_ENTRY), instance, def, 0, 0, "Mapped object " #sub)
/* PDO mapping parameter (a RECORD in CiA 301): count (0..8) and eight entries 0xIIIISSLL. */
#define PDO_MAP(index, instance, name, count, e1, e2, e3, e4)                                              \
  ROW(index, 0, REC, T_U8, KIWI_OD_RW, PREOP | RANGE, V(PDO_MAP_COUNT), instance, count, 0,                \
      KIWI_OD_PDO_MAX_ENTRIES, name),                                                                      \
  MAP_ENTRY(index, 1, instance, e1), MAP_ENTRY(index, 2, instance, e2), MAP_ENTRY(index, 3, instance, e3), \
  MAP_ENTRY(index, 4, instance, e4), MAP_ENTRY(index, 5, instance, 0), MAP_ENTRY(index, 6, instance, 0),   \
  MAP_ENTRY(index, 7, instance, 0), MAP_ENTRY(index, 8, instance, 0)

#define ERROR_FIELD(sub) \
  ROW(0x1003, sub, ARR, T_U32, KIWI_OD_RO, 0, V(ERROR_FIELD), sub - 1, 0, 0, 0, "Standard error field " #sub)

/* PID gains of one loop: controller type (0 P, 1 PI, 2 PD, 3 PID) and kp, ki, kd. */
#define GAINS(index, var, name, type, kp, ki, kd)                                                        \
  SUB0(index, REC, 4, name),                                                                            \
  ROW(index, 1, REC, T_U8, KIWI_OD_RW, RANGE, var, 1, type, 0, 3, "Controller type"),                  \
  ROW(index, 2, REC, T_F32, KIWI_OD_RW, 0, var, 2, kp, 0, 0, "kp"),                                      \
  ROW(index, 3, REC, T_F32, KIWI_OD_RW, 0, var, 3, ki, 0, 0, "ki"),                                      \
  ROW(index, 4, REC, T_F32, KIWI_OD_RW, 0, var, 4, kd, 0, 0, "kd")

static const kiwi_od_entry_t kiwi_od_rows[] = {
  ROW(0x1000, 0, VAR, T_U32, KIWI_OD_CONST, 0, V(CONST), 0, KIWI_OD_DEVICE_TYPE, 0, 0, "Device type"),
  ROW(0x1001, 0, VAR, T_U8, KIWI_OD_RO, TPDO, V(ERROR_REGISTER), 0, 0, 0, 0, "Error register"),
  ROW(0x1003, 0, ARR, T_U8, KIWI_OD_RW, RANGE, V(ERROR_COUNT), 0, 0, 0, 0, "Pre-defined error field"),
  ERROR_FIELD(1), ERROR_FIELD(2), ERROR_FIELD(3), ERROR_FIELD(4),
  ERROR_FIELD(5), ERROR_FIELD(6), ERROR_FIELD(7), ERROR_FIELD(8),
  ROW(0x1005, 0, VAR, T_U32, KIWI_OD_RW, PREOP, V(COB_SYNC), 0, 0x80, 0, 0, "COB-ID SYNC"),
  STR(0x1008, "Manufacturer device name", "kiwi_servo"),
  STR(0x1009, "Manufacturer hardware version", "kiwi brushed-DC amplifier"),
  STR(0x100A, "Manufacturer software version", "kiwi_servo firmware 1.1"),
  ROW(0x1014, 0, VAR, T_U32, KIWI_OD_RW, PREOP | NODE, V(COB_EMCY), 0, 0x80, 0, 0, "COB-ID EMCY"),
  ROW(0x1017, 0, VAR, T_U16, KIWI_OD_RW, 0, V(HEARTBEAT_MS), 0, 100, 0, 0, "Producer heartbeat time"),
  SUB0(0x1018, REC, 4, "Identity object"),
  ROW(0x1018, 1, REC, T_U32, KIWI_OD_RO, 0, V(CONST), 0, KIWI_OD_VENDOR_ID, 0, 0, "Vendor-ID"),
  ROW(0x1018, 2, REC, T_U32, KIWI_OD_RO, 0, V(PRODUCT_CODE), 0, 0x0001, 0, 0, "Product code"),
  ROW(0x1018, 3, REC, T_U32, KIWI_OD_RO, 0, V(REVISION), 0, 0x00010001, 0, 0, "Revision number"),
  ROW(0x1018, 4, REC, T_U32, KIWI_OD_RO, 0, V(SERIAL), 0, 0, 0, 0, "Serial number"),

  /* RPDOs act on arrival: transmission type 254/255 (event driven) only */
  PDO_COMM(0x1400, 0, 0x200, 254, 255, 255, "RPDO1 communication parameter"),
  PDO_COMM(0x1401, 1, 0x300, 254, 255, 255, "RPDO2 communication parameter"),
  PDO_COMM(0x1402, 2, 0x400, 254, 255, 255, "RPDO3 communication parameter"),
  /* defaults: the shared protocol header's KIWI_CO_MAP_* (the master checks against them) */
  PDO_MAP(0x1600, 0, "RPDO1 mapping parameter", KIWI_CO_MAP_RPDO1_COUNT, KIWI_CO_MAP_RPDO1_1, KIWI_CO_MAP_RPDO1_2,
          KIWI_CO_MAP_RPDO1_3, 0),
  PDO_MAP(0x1601, 1, "RPDO2 mapping parameter", KIWI_CO_MAP_RPDO2_COUNT, KIWI_CO_MAP_RPDO2_1, KIWI_CO_MAP_RPDO2_2, 0,
          0),
  PDO_MAP(0x1602, 2, "RPDO3 mapping parameter", KIWI_CO_MAP_RPDO3_COUNT, KIWI_CO_MAP_RPDO3_1, KIWI_CO_MAP_RPDO3_2,
          KIWI_CO_MAP_RPDO3_3, 0),
  /* TPDOs on every n-th SYNC: transmission type n = 1..240 (TPDO2: tpdo2_sync_divider) */
  PDO_COMM(0x1800, 3, 0x180, 1, 240, 1, "TPDO1 communication parameter"),
  PDO_COMM(0x1801, 4, 0x280, 1, 240, 1, "TPDO2 communication parameter"),
  PDO_MAP(0x1A00, 3, "TPDO1 mapping parameter", KIWI_CO_MAP_TPDO1_COUNT, KIWI_CO_MAP_TPDO1_1, KIWI_CO_MAP_TPDO1_2,
          KIWI_CO_MAP_TPDO1_3, 0),
  PDO_MAP(0x1A01, 4, "TPDO2 mapping parameter", KIWI_CO_MAP_TPDO2_COUNT, KIWI_CO_MAP_TPDO2_1, KIWI_CO_MAP_TPDO2_2,
          KIWI_CO_MAP_TPDO2_3, KIWI_CO_MAP_TPDO2_4),

  /* Manufacturer objects */
  ROW(0x2001, 0, VAR, T_U16, KIWI_OD_RO, TPDO, V(FAULT_BITS), 0, 0, 0, 0, "Latched fault bits"),
  ROW(0x2002, 0, VAR, T_I16, KIWI_OD_RO, TPDO, V(CURRENT_ACTUAL), 0, 0, 0, 0, "Current actual mA"),
  ROW(0x2003, 0, VAR, T_I16, KIWI_OD_RO, TPDO, V(CURRENT_DEMAND), 0, 0, 0, 0, "Current demand mA"),
  /* the 16-bit forms of 0x606C and 0x6079 that the default TPDOs carry */
  ROW(0x2004, 0, VAR, T_I16, KIWI_OD_RO, TPDO, V(VELOCITY_ACTUAL_DRAD_S), 0, 0, 0, 0,
      "Velocity actual value 0.1 rad/s"),
  ROW(0x2005, 0, VAR, T_U16, KIWI_OD_RO, TPDO, V(DC_LINK_VOLTAGE_MV16), 0, 0, 0, 0, "DC link circuit voltage mV"),
  GAINS(0x2010, V(VELOCITY_GAINS), "Velocity loop gains A per rad/s", 1, 0x3DCCCCCD, 0x40000000, 0),
  GAINS(0x2011, V(POSITION_GAINS), "Position loop gains rad/s per rad", 0, 0x42200000, 0, 0),
  SUB0(0x2012, REC, 2, "Current loop gains V per A"),
  ROW(0x2012, 1, REC, T_F32, KIWI_OD_RW, 0, V(CURRENT_GAINS), 1, 0x3F800000, 0, 0, "kp"),
  ROW(0x2012, 2, REC, T_F32, KIWI_OD_RW, 0, V(CURRENT_GAINS), 2, 0x459C4000, 0, 0, "ki"),
  ROW(0x2100, 0, VAR, T_U32, KIWI_OD_WO, PREOP, V(RESTORE_PDO), 0, 0, 0, 0, "Restore default PDO configuration"),

  /* CiA 402 */
  ROW(0x603F, 0, VAR, T_U16, KIWI_OD_RO, TPDO, V(ERROR_CODE), 0, 0, 0, 0, "Error code"),
  ROW(0x6040, 0, VAR, T_U16, KIWI_OD_RW, RPDO | OPER, V(CONTROLWORD), 0, 0, 0, 0, "Controlword"),
  ROW(0x6041, 0, VAR, T_U16, KIWI_OD_RO, TPDO, V(STATUSWORD), 0, 0, 0, 0, "Statusword"),
  ROW(0x605A, 0, VAR, T_I16, KIWI_OD_CONST, 0, V(CONST), 0, 6, 0, 0, "Quick stop option code"),
  ROW(0x605E, 0, VAR, T_I16, KIWI_OD_CONST, 0, V(CONST), 0, 2, 0, 0, "Fault reaction option code"),
  ROW(0x6060, 0, VAR, T_I8, KIWI_OD_RW, RPDO, V(MODE), 0, 9, 0, 0, "Modes of operation"),
  ROW(0x6061, 0, VAR, T_I8, KIWI_OD_RO, TPDO, V(MODE_DISPLAY), 0, 9, 0, 0, "Modes of operation display"),
  ROW(0x6064, 0, VAR, T_I32, KIWI_OD_RO, TPDO, V(POSITION_ACTUAL), 0, 0, 0, 0, "Position actual value"),
  ROW(0x606C, 0, VAR, T_I32, KIWI_OD_RO, TPDO, V(VELOCITY_ACTUAL), 0, 0, 0, 0, "Velocity actual value"),
  ROW(0x6076, 0, VAR, T_U32, KIWI_OD_RO, 0, V(RATED_TORQUE), 0, 150, 0, 0, "Motor rated torque"),
  ROW(0x6079, 0, VAR, T_U32, KIWI_OD_RO, TPDO, V(DC_LINK_VOLTAGE), 0, 0, 0, 0, "DC link circuit voltage"),
  ROW(0x607A, 0, VAR, T_I32, KIWI_OD_RW, RPDO | OPER, V(TARGET_POSITION), 0, 0, 0, 0, "Target position"),
  ROW(0x60B1, 0, VAR, T_I32, KIWI_OD_RW, RPDO | OPER, V(VELOCITY_OFFSET), 0, 0, 0, 0, "Velocity offset"),
  ROW(0x60B2, 0, VAR, T_I16, KIWI_OD_RW, RPDO | OPER, V(TORQUE_OFFSET), 0, 0, 0, 0, "Torque offset"),
  ROW(0x60E0, 0, VAR, T_U16, KIWI_OD_RW, RPDO | OPER, V(POSITIVE_TORQUE_LIMIT), 0, 0xFFFF, 0, 0,
      "Positive torque limit value"),
  ROW(0x60E1, 0, VAR, T_U16, KIWI_OD_RW, RPDO | OPER, V(NEGATIVE_TORQUE_LIMIT), 0, 0xFFFF, 0, 0,
      "Negative torque limit value"),
  ROW(0x60FF, 0, VAR, T_I32, KIWI_OD_RW, RPDO | OPER, V(TARGET_VELOCITY), 0, 0, 0, 0, "Target velocity"),
  ROW(0x6502, 0, VAR, T_U32, KIWI_OD_CONST, 0, V(CONST), 0, KIWI_OD_SUPPORTED_MODES, 0, 0,
      "Supported drive modes"),
};

const kiwi_od_entry_t *kiwi_od_table(uint16_t *count) {
  if (count) *count = (uint16_t)(sizeof kiwi_od_rows / sizeof kiwi_od_rows[0]);
  return kiwi_od_rows;
}

const kiwi_od_entry_t *kiwi_od_find(uint16_t index, uint8_t subindex, int *index_exists) {
  /* binary search for the first row of the index, then its subindices */
  uint16_t lo = 0, hi = (uint16_t)(sizeof kiwi_od_rows / sizeof kiwi_od_rows[0]);
  const uint16_t n = hi;
  if (index_exists) *index_exists = 0;
  while (lo < hi) {
    const uint16_t mid = (uint16_t)((lo + hi) / 2u);
    if (kiwi_od_rows[mid].index < index) lo = (uint16_t)(mid + 1u);
    else hi = mid;
  }
  for (; lo < n && kiwi_od_rows[lo].index == index; ++lo) {
    if (index_exists) *index_exists = 1;
    if (kiwi_od_rows[lo].subindex == subindex) return &kiwi_od_rows[lo];
  }
  return NULL;
}

uint8_t kiwi_od_type_size(uint16_t data_type) {
  switch (data_type) {
    case KIWI_OD_TYPE_BOOLEAN:
    case KIWI_OD_TYPE_INTEGER8:
    case KIWI_OD_TYPE_UNSIGNED8: return 1u;
    case KIWI_OD_TYPE_INTEGER16:
    case KIWI_OD_TYPE_UNSIGNED16: return 2u;
    case KIWI_OD_TYPE_INTEGER32:
    case KIWI_OD_TYPE_UNSIGNED32:
    case KIWI_OD_TYPE_REAL32: return 4u;
    default: return 0u;
  }
}

// libFuzzer target: every CANopen decoder of kiwi_canopen.h on arbitrary frames (including
// a DLC above 8 and any flag bits). A decoder must reject what is not its frame, and what it
// accepts must encode back to a frame that decodes to the same fields.
#include "kiwi_protocol/kiwi_canopen.h"

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace {

// 14 input bytes per frame: id (4), flags, dlc, data (8).
bool nextFrame(const uint8_t*& data, std::size_t& size, kiwi_can_frame_t& f) {
  if (size < 14) return false;
  std::memcpy(&f.id, data, 4);
  f.flags = data[4];
  f.dlc = data[5];
  std::memcpy(f.data, data + 6, 8);
  data += 14;
  size -= 14;
  return true;
}

#define CHECK(condition) \
  do {                   \
    if (!(condition)) __builtin_trap(); \
  } while (0)

void checkFrame(const kiwi_can_frame_t& f) {
  const uint8_t node = static_cast<uint8_t>(f.id & KIWI_CO_NODE_MASK);
  kiwi_can_frame_t again;

  kiwi_co_nmt_t nmt;
  if (kiwi_co_nmt_decode(&f, &nmt) == KIWI_CO_OK) {
    CHECK(f.dlc == KIWI_CO_NMT_DLC);
    CHECK(kiwi_co_nmt_encode(&again, nmt.command, nmt.node_id) == KIWI_CO_OK);
    kiwi_co_nmt_t nmt2;
    CHECK(kiwi_co_nmt_decode(&again, &nmt2) == KIWI_CO_OK && nmt2.command == nmt.command && nmt2.node_id == nmt.node_id);
  }
  uint8_t counter = 0;
  if (kiwi_co_sync_decode(&f, &counter) == KIWI_CO_OK) CHECK(f.dlc <= 1);
  uint8_t state = 0;
  if (kiwi_co_heartbeat_decode(&f, node, &state) == KIWI_CO_OK) CHECK(f.dlc == KIWI_CO_HEARTBEAT_DLC);
  kiwi_co_emcy_t emcy;
  if (kiwi_co_emcy_decode(&f, node, &emcy) == KIWI_CO_OK) {
    CHECK(kiwi_co_emcy_encode(&again, node, &emcy) == KIWI_CO_OK);
    kiwi_co_emcy_t e2;
    CHECK(kiwi_co_emcy_decode(&again, node, &e2) == KIWI_CO_OK && e2.error_code == emcy.error_code &&
          e2.error_register == emcy.error_register && e2.fault_bits == emcy.fault_bits);
  }
  kiwi_co_rpdo1_t r1;
  if (kiwi_co_rpdo1_decode(&f, node, &r1) == KIWI_CO_OK) {
    CHECK(kiwi_co_rpdo1_encode(&again, node, &r1) == KIWI_CO_OK);
    kiwi_co_rpdo1_t r1b;
    CHECK(kiwi_co_rpdo1_decode(&again, node, &r1b) == KIWI_CO_OK && r1b.controlword == r1.controlword &&
          r1b.target_velocity_mrad_s == r1.target_velocity_mrad_s && r1b.mode_of_operation == r1.mode_of_operation);
  }
  kiwi_co_rpdo2_t r2;
  if (kiwi_co_rpdo2_decode(&f, node, &r2) == KIWI_CO_OK) {
    CHECK(kiwi_co_rpdo2_encode(&again, node, &r2) == KIWI_CO_OK);
    kiwi_co_rpdo2_t r2b;
    CHECK(kiwi_co_rpdo2_decode(&again, node, &r2b) == KIWI_CO_OK && r2b.target_position_inc == r2.target_position_inc &&
          r2b.velocity_offset_mrad_s == r2.velocity_offset_mrad_s);
  }
  kiwi_co_rpdo3_t r3;
  if (kiwi_co_rpdo3_decode(&f, node, &r3) == KIWI_CO_OK) {
    CHECK(f.dlc == KIWI_CO_RPDO3_DLC && f.id == KIWI_CO_COB_RPDO3 + node &&
          (f.flags & (KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR | KIWI_CAN_FLAG_ERROR)) == 0);
    CHECK(kiwi_co_rpdo3_encode(&again, node, &r3) == KIWI_CO_OK);
    CHECK(std::memcmp(again.data, f.data, KIWI_CO_RPDO3_DLC) == 0);  // every bit is a field
    kiwi_co_rpdo3_t r3b;
    CHECK(kiwi_co_rpdo3_decode(&again, node, &r3b) == KIWI_CO_OK &&
          r3b.torque_offset_permille == r3.torque_offset_permille &&
          r3b.positive_torque_limit_permille == r3.positive_torque_limit_permille &&
          r3b.negative_torque_limit_permille == r3.negative_torque_limit_permille);
  }
  kiwi_co_tpdo1_t t1;
  if (kiwi_co_tpdo1_decode(&f, node, &t1) == KIWI_CO_OK) {
    CHECK(kiwi_co_tpdo1_encode(&again, node, &t1) == KIWI_CO_OK);
    kiwi_co_tpdo1_t t1b;
    CHECK(kiwi_co_tpdo1_decode(&again, node, &t1b) == KIWI_CO_OK && t1b.position_actual_inc == t1.position_actual_inc &&
          t1b.velocity_actual_drad_s == t1.velocity_actual_drad_s && t1b.statusword == t1.statusword);
  }
  kiwi_co_tpdo2_t t2;
  if (kiwi_co_tpdo2_decode(&f, node, &t2) == KIWI_CO_OK) {
    CHECK(kiwi_co_tpdo2_encode(&again, node, &t2) == KIWI_CO_OK);
    kiwi_co_tpdo2_t t2b;
    CHECK(kiwi_co_tpdo2_decode(&again, node, &t2b) == KIWI_CO_OK && t2b.current_actual_mA == t2.current_actual_mA &&
          t2b.bus_voltage_mV == t2.bus_voltage_mV && t2b.fault_bits == t2.fault_bits &&
          t2b.current_demand_mA == t2.current_demand_mA);
  }
  // The state-machine helpers accept any word.
  (void)kiwi_co402_state_from_statusword(static_cast<uint16_t>(f.data[0] | (f.data[1] << 8)));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  kiwi_can_frame_t frame;
  while (nextFrame(data, size, frame)) checkFrame(frame);
  return 0;
}

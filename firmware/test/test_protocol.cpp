// Encoders/decoders of include/kiwi_protocol/kiwi_canopen.h: exact bytes,
// round trips, and rejection of wrong flags, ids, DLCs and values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "kiwi_protocol/kiwi_canopen.h"

namespace {

kiwi_can_frame_t frame(uint32_t id, uint8_t dlc, std::initializer_list<uint8_t> bytes = {}) {
  kiwi_can_frame_t f{};
  f.id = id;
  f.dlc = dlc;
  int i = 0;
  for (uint8_t b : bytes) f.data[i++] = b;
  return f;
}

void expect_bytes(const kiwi_can_frame_t &f, std::initializer_list<uint8_t> bytes) {
  ASSERT_EQ(f.dlc, bytes.size());
  int i = 0;
  for (uint8_t b : bytes) EXPECT_EQ(f.data[i++], b) << "byte " << (i - 1);
}

}  // namespace

TEST(Protocol, NmtRoundTripAllCommands) {
  const uint8_t cmds[] = {KIWI_CO_NMT_START, KIWI_CO_NMT_STOP, KIWI_CO_NMT_ENTER_PRE_OPERATIONAL,
                          KIWI_CO_NMT_RESET_NODE, KIWI_CO_NMT_RESET_COMMUNICATION};
  for (uint8_t c : cmds) {
    for (uint8_t node : {0, 1, 127}) {
      kiwi_can_frame_t f;
      ASSERT_EQ(kiwi_co_nmt_encode(&f, c, node), KIWI_CO_OK);
      EXPECT_EQ(f.id, 0x000u);
      EXPECT_EQ(f.flags, 0u);
      expect_bytes(f, {c, node});
      kiwi_co_nmt_t d{};
      ASSERT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_OK);
      EXPECT_EQ(d.command, c);
      EXPECT_EQ(d.node_id, node);
    }
  }
}

TEST(Protocol, NmtRejects) {
  kiwi_can_frame_t f;
  kiwi_co_nmt_t d{0x55, 0x55};
  EXPECT_EQ(kiwi_co_nmt_encode(&f, 0x03, 1), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_nmt_encode(&f, KIWI_CO_NMT_START, 128), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_nmt_encode(nullptr, KIWI_CO_NMT_START, 1), KIWI_CO_ERR_NULL);
  f = frame(0x000, 1, {1});
  EXPECT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_ERR_DLC);
  f = frame(0x000, 3, {1, 1, 0});
  EXPECT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_ERR_DLC);
  f = frame(0x001, 2, {1, 1});
  EXPECT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_ERR_ID);
  f = frame(0x000, 2, {0x03, 1});
  EXPECT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_ERR_VALUE);
  f = frame(0x000, 2, {1, 200});
  EXPECT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_ERR_VALUE);
  f = frame(0x000, 2, {1, 1});
  f.flags = KIWI_CAN_FLAG_EXTENDED;
  EXPECT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_ERR_FRAME);
  f.flags = KIWI_CAN_FLAG_RTR;
  EXPECT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_ERR_FRAME);
  f.flags = KIWI_CAN_FLAG_ERROR;
  EXPECT_EQ(kiwi_co_nmt_decode(&f, &d), KIWI_CO_ERR_FRAME);
  EXPECT_EQ(kiwi_co_nmt_decode(nullptr, &d), KIWI_CO_ERR_NULL);
  // a rejected frame leaves the output untouched
  EXPECT_EQ(d.command, 0x55);
  EXPECT_EQ(d.node_id, 0x55);
}

TEST(Protocol, NmtNextState) {
  using S = kiwi_co_nmt_state_t;
  const S pre = KIWI_CO_NMT_STATE_PRE_OPERATIONAL;
  EXPECT_EQ(kiwi_co_nmt_next_state(pre, KIWI_CO_NMT_START), KIWI_CO_NMT_STATE_OPERATIONAL);
  EXPECT_EQ(kiwi_co_nmt_next_state(KIWI_CO_NMT_STATE_OPERATIONAL, KIWI_CO_NMT_STOP), KIWI_CO_NMT_STATE_STOPPED);
  EXPECT_EQ(kiwi_co_nmt_next_state(KIWI_CO_NMT_STATE_STOPPED, KIWI_CO_NMT_ENTER_PRE_OPERATIONAL), pre);
  EXPECT_EQ(kiwi_co_nmt_next_state(KIWI_CO_NMT_STATE_OPERATIONAL, KIWI_CO_NMT_RESET_NODE), KIWI_CO_NMT_STATE_BOOTUP);
  EXPECT_EQ(kiwi_co_nmt_next_state(pre, KIWI_CO_NMT_RESET_COMMUNICATION), KIWI_CO_NMT_STATE_BOOTUP);
  EXPECT_EQ(kiwi_co_nmt_next_state(pre, 0x42), pre);
}

TEST(Protocol, Sync) {
  kiwi_can_frame_t f;
  uint8_t counter = 99;
  ASSERT_EQ(kiwi_co_sync_encode(&f, 0), KIWI_CO_OK);
  EXPECT_EQ(f.id, 0x080u);
  EXPECT_EQ(f.dlc, 0u);
  ASSERT_EQ(kiwi_co_sync_decode(&f, &counter), KIWI_CO_OK);
  EXPECT_EQ(counter, 0u);
  ASSERT_EQ(kiwi_co_sync_encode(&f, 7), KIWI_CO_OK);
  expect_bytes(f, {7});
  ASSERT_EQ(kiwi_co_sync_decode(&f, &counter), KIWI_CO_OK);
  EXPECT_EQ(counter, 7u);
  EXPECT_EQ(kiwi_co_sync_encode(&f, 241), KIWI_CO_ERR_VALUE);
  f = frame(0x080, 2);
  EXPECT_EQ(kiwi_co_sync_decode(&f, &counter), KIWI_CO_ERR_DLC);
  f = frame(0x080, 1, {0});
  EXPECT_EQ(kiwi_co_sync_decode(&f, &counter), KIWI_CO_ERR_VALUE);
  f = frame(0x081, 0);  // that is EMCY of node 1
  EXPECT_EQ(kiwi_co_sync_decode(&f, &counter), KIWI_CO_ERR_ID);
  f = frame(0x080, 0);
  f.flags = KIWI_CAN_FLAG_RTR;
  EXPECT_EQ(kiwi_co_sync_decode(&f, &counter), KIWI_CO_ERR_FRAME);
}

TEST(Protocol, HeartbeatAllStates) {
  for (uint8_t s : {0x00, 0x04, 0x05, 0x7F}) {
    kiwi_can_frame_t f;
    ASSERT_EQ(kiwi_co_heartbeat_encode(&f, 3, s), KIWI_CO_OK);
    EXPECT_EQ(f.id, 0x703u);
    expect_bytes(f, {s});
    uint8_t d = 0xEE;
    ASSERT_EQ(kiwi_co_heartbeat_decode(&f, 3, &d), KIWI_CO_OK);
    EXPECT_EQ(d, s);
    EXPECT_EQ(kiwi_co_heartbeat_decode(&f, 2, &d), KIWI_CO_ERR_ID);
  }
  kiwi_can_frame_t f;
  uint8_t d = 0;
  EXPECT_EQ(kiwi_co_heartbeat_encode(&f, 0, 0x05), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_heartbeat_encode(&f, 1, 0x06), KIWI_CO_ERR_VALUE);
  f = frame(0x701, 0);
  EXPECT_EQ(kiwi_co_heartbeat_decode(&f, 1, &d), KIWI_CO_ERR_DLC);
  f = frame(0x701, 1, {0x85});  // toggle bit of node guarding
  EXPECT_EQ(kiwi_co_heartbeat_decode(&f, 1, &d), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_heartbeat_decode(&f, 0, &d), KIWI_CO_ERR_VALUE);
}

TEST(Protocol, EmcyBytesAndRoundTrip) {
  kiwi_co_emcy_t e{KIWI_CO_EMCY_FOLLOWING_ERROR, 0x21, 0x0102};
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_co_emcy_encode(&f, 5, &e), KIWI_CO_OK);
  EXPECT_EQ(f.id, 0x085u);
  expect_bytes(f, {0x11, 0x86, 0x21, 0x02, 0x01, 0, 0, 0});
  kiwi_co_emcy_t d{};
  ASSERT_EQ(kiwi_co_emcy_decode(&f, 5, &d), KIWI_CO_OK);
  EXPECT_EQ(d.error_code, 0x8611u);
  EXPECT_EQ(d.error_register, 0x21u);
  EXPECT_EQ(d.fault_bits, 0x0102u);
  EXPECT_EQ(kiwi_co_emcy_decode(&f, 6, &d), KIWI_CO_ERR_ID);
  f.dlc = 7;
  EXPECT_EQ(kiwi_co_emcy_decode(&f, 5, &d), KIWI_CO_ERR_DLC);
  EXPECT_EQ(kiwi_co_emcy_encode(&f, 128, &e), KIWI_CO_ERR_VALUE);
}

TEST(Protocol, Rpdo1BytesAndRoundTrip) {
  kiwi_co_rpdo1_t p{0x000F, -1234567, KIWI_CO_MODE_CSV};
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_co_rpdo1_encode(&f, 2, &p), KIWI_CO_OK);
  EXPECT_EQ(f.id, 0x202u);
  // -1234567 = 0xFFED2979
  expect_bytes(f, {0x0F, 0x00, 0x79, 0x29, 0xED, 0xFF, 0x09});
  kiwi_co_rpdo1_t d{};
  ASSERT_EQ(kiwi_co_rpdo1_decode(&f, 2, &d), KIWI_CO_OK);
  EXPECT_EQ(d.controlword, 0x000Fu);
  EXPECT_EQ(d.target_velocity_mrad_s, -1234567);
  EXPECT_EQ(d.mode_of_operation, 9);
  p = {0x0080, std::numeric_limits<int32_t>::min(), -1};
  ASSERT_EQ(kiwi_co_rpdo1_encode(&f, 2, &p), KIWI_CO_OK);
  ASSERT_EQ(kiwi_co_rpdo1_decode(&f, 2, &d), KIWI_CO_OK);
  EXPECT_EQ(d.target_velocity_mrad_s, std::numeric_limits<int32_t>::min());
  EXPECT_EQ(d.mode_of_operation, -1);
  EXPECT_EQ(kiwi_co_rpdo1_decode(&f, 3, &d), KIWI_CO_ERR_ID);
  f.dlc = 8;
  EXPECT_EQ(kiwi_co_rpdo1_decode(&f, 2, &d), KIWI_CO_ERR_DLC);
  f.dlc = 6;
  EXPECT_EQ(kiwi_co_rpdo1_decode(&f, 2, &d), KIWI_CO_ERR_DLC);
}

TEST(Protocol, Rpdo2BytesAndRoundTrip) {
  kiwi_co_rpdo2_t p{-2, 1000};
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_co_rpdo2_encode(&f, 1, &p), KIWI_CO_OK);
  EXPECT_EQ(f.id, 0x301u);
  expect_bytes(f, {0xFE, 0xFF, 0xFF, 0xFF, 0xE8, 0x03, 0x00, 0x00});
  kiwi_co_rpdo2_t d{};
  ASSERT_EQ(kiwi_co_rpdo2_decode(&f, 1, &d), KIWI_CO_OK);
  EXPECT_EQ(d.target_position_inc, -2);
  EXPECT_EQ(d.velocity_offset_mrad_s, 1000);
  f.dlc = 4;
  EXPECT_EQ(kiwi_co_rpdo2_decode(&f, 1, &d), KIWI_CO_ERR_DLC);
  f = frame(0x201, 8);
  EXPECT_EQ(kiwi_co_rpdo2_decode(&f, 1, &d), KIWI_CO_ERR_ID);
}

TEST(Protocol, Rpdo3BytesAndRoundTrip) {
  kiwi_co_rpdo3_t p{-1234, 800, 65535};
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_co_rpdo3_encode(&f, 3, &p), KIWI_CO_OK);
  EXPECT_EQ(f.id, 0x403u);
  EXPECT_EQ(f.flags, 0u);
  // -1234 = 0xFB2E, 800 = 0x0320
  expect_bytes(f, {0x2E, 0xFB, 0x20, 0x03, 0xFF, 0xFF});
  kiwi_co_rpdo3_t d{};
  ASSERT_EQ(kiwi_co_rpdo3_decode(&f, 3, &d), KIWI_CO_OK);
  EXPECT_EQ(d.torque_offset_permille, -1234);
  EXPECT_EQ(d.positive_torque_limit_permille, 800u);
  EXPECT_EQ(d.negative_torque_limit_permille, 65535u);
  // the extremes of each field, both ways round
  const kiwi_co_rpdo3_t extremes[] = {{-32768, 65535, 0}, {32767, 0, 65535}, {0, 0, 0}, {-1, 1, 1}};
  for (const kiwi_co_rpdo3_t &e : extremes) {
    ASSERT_EQ(kiwi_co_rpdo3_encode(&f, 127, &e), KIWI_CO_OK);
    EXPECT_EQ(f.id, 0x47Fu);
    ASSERT_EQ(kiwi_co_rpdo3_decode(&f, 127, &d), KIWI_CO_OK);
    EXPECT_EQ(d.torque_offset_permille, e.torque_offset_permille);
    EXPECT_EQ(d.positive_torque_limit_permille, e.positive_torque_limit_permille);
    EXPECT_EQ(d.negative_torque_limit_permille, e.negative_torque_limit_permille);
  }
  p = {-32768, 65535, 0};
  ASSERT_EQ(kiwi_co_rpdo3_encode(&f, 1, &p), KIWI_CO_OK);
  expect_bytes(f, {0x00, 0x80, 0xFF, 0xFF, 0x00, 0x00});
}

TEST(Protocol, Rpdo3Rejects) {
  kiwi_co_rpdo3_t p{100, 200, 300};
  kiwi_can_frame_t good;
  ASSERT_EQ(kiwi_co_rpdo3_encode(&good, 2, &p), KIWI_CO_OK);
  const kiwi_co_rpdo3_t sentinel{7, 7, 7};
  kiwi_co_rpdo3_t d = sentinel;
  auto untouched = [&]() {
    return d.torque_offset_permille == 7 && d.positive_torque_limit_permille == 7 &&
           d.negative_torque_limit_permille == 7;
  };
  kiwi_can_frame_t f = good;
  EXPECT_EQ(kiwi_co_rpdo3_decode(&f, 1, &d), KIWI_CO_ERR_ID);  // another node's
  for (uint8_t dlc : {0, 5, 7, 8, 15}) {
    f = good;
    f.dlc = dlc;
    EXPECT_EQ(kiwi_co_rpdo3_decode(&f, 2, &d), KIWI_CO_ERR_DLC) << int(dlc);
  }
  f = good;
  f.flags = KIWI_CAN_FLAG_EXTENDED;
  EXPECT_EQ(kiwi_co_rpdo3_decode(&f, 2, &d), KIWI_CO_ERR_FRAME);
  f.flags = KIWI_CAN_FLAG_RTR;
  EXPECT_EQ(kiwi_co_rpdo3_decode(&f, 2, &d), KIWI_CO_ERR_FRAME);
  f = frame(0x302, 6);  // RPDO2's id with RPDO3's length
  EXPECT_EQ(kiwi_co_rpdo3_decode(&f, 2, &d), KIWI_CO_ERR_ID);
  f = frame(0x502, 6);
  EXPECT_EQ(kiwi_co_rpdo3_decode(&f, 2, &d), KIWI_CO_ERR_ID);
  EXPECT_TRUE(untouched());
  EXPECT_EQ(kiwi_co_rpdo3_decode(&good, 0, &d), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_rpdo3_decode(&good, 2, nullptr), KIWI_CO_ERR_NULL);
  EXPECT_EQ(kiwi_co_rpdo3_decode(nullptr, 2, &d), KIWI_CO_ERR_NULL);
  EXPECT_TRUE(untouched());
  EXPECT_EQ(kiwi_co_rpdo3_encode(&f, 0, &p), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_rpdo3_encode(&f, 128, &p), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_rpdo3_encode(&f, 1, nullptr), KIWI_CO_ERR_NULL);
  EXPECT_EQ(kiwi_co_rpdo3_encode(nullptr, 1, &p), KIWI_CO_ERR_NULL);
  // the dispatcher's split
  EXPECT_EQ(kiwi_co_cob_function(good.id), static_cast<uint32_t>(KIWI_CO_COB_RPDO3));
  EXPECT_EQ(kiwi_co_cob_node(good.id), 2u);
}

TEST(Protocol, Tpdo1BytesAndRoundTrip) {
  kiwi_co_tpdo1_t p{std::numeric_limits<int32_t>::min(), -300, 0x1237};
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_co_tpdo1_encode(&f, 127, &p), KIWI_CO_OK);
  EXPECT_EQ(f.id, 0x1FFu);
  expect_bytes(f, {0x00, 0x00, 0x00, 0x80, 0xD4, 0xFE, 0x37, 0x12});
  kiwi_co_tpdo1_t d{};
  ASSERT_EQ(kiwi_co_tpdo1_decode(&f, 127, &d), KIWI_CO_OK);
  EXPECT_EQ(d.position_actual_inc, std::numeric_limits<int32_t>::min());
  EXPECT_EQ(d.velocity_actual_drad_s, -300);
  EXPECT_EQ(d.statusword, 0x1237u);
  f.dlc = 6;
  EXPECT_EQ(kiwi_co_tpdo1_decode(&f, 127, &d), KIWI_CO_ERR_DLC);
  f.dlc = 8;
  f.flags = KIWI_CAN_FLAG_EXTENDED;
  EXPECT_EQ(kiwi_co_tpdo1_decode(&f, 127, &d), KIWI_CO_ERR_FRAME);
}

TEST(Protocol, Tpdo2BytesAndRoundTrip) {
  kiwi_co_tpdo2_t p{-5000, 25200, KIWI_FAULT_OVERCURRENT | KIWI_FAULT_OVERVOLTAGE, 32767};
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_co_tpdo2_encode(&f, 3, &p), KIWI_CO_OK);
  EXPECT_EQ(f.id, 0x283u);
  expect_bytes(f, {0x78, 0xEC, 0x70, 0x62, 0x21, 0x00, 0xFF, 0x7F});
  kiwi_co_tpdo2_t d{};
  ASSERT_EQ(kiwi_co_tpdo2_decode(&f, 3, &d), KIWI_CO_OK);
  EXPECT_EQ(d.current_actual_mA, -5000);
  EXPECT_EQ(d.bus_voltage_mV, 25200u);
  EXPECT_EQ(d.fault_bits, 0x21u);
  EXPECT_EQ(d.current_demand_mA, 32767);
  EXPECT_EQ(kiwi_co_tpdo2_decode(&f, 4, &d), KIWI_CO_ERR_ID);
  f.dlc = 0;
  EXPECT_EQ(kiwi_co_tpdo2_decode(&f, 3, &d), KIWI_CO_ERR_DLC);
}

TEST(Protocol, EncodersRejectBadNodeAndNull) {
  kiwi_can_frame_t f;
  kiwi_co_rpdo1_t r1{};
  kiwi_co_rpdo2_t r2{};
  kiwi_co_tpdo1_t t1{};
  kiwi_co_tpdo2_t t2{};
  EXPECT_EQ(kiwi_co_rpdo1_encode(&f, 0, &r1), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_rpdo2_encode(&f, 128, &r2), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_tpdo1_encode(&f, 0, &t1), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_tpdo2_encode(&f, 200, &t2), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_co_tpdo2_encode(&f, 1, nullptr), KIWI_CO_ERR_NULL);
  EXPECT_EQ(kiwi_co_tpdo1_decode(&f, 1, nullptr), KIWI_CO_ERR_NULL);
}

TEST(Protocol, CobIdSplit) {
  EXPECT_EQ(kiwi_co_cob_function(0x183), static_cast<uint32_t>(KIWI_CO_COB_TPDO1));
  EXPECT_EQ(kiwi_co_cob_node(0x183), 3);
  EXPECT_EQ(kiwi_co_cob_function(0x77F), static_cast<uint32_t>(KIWI_CO_COB_HEARTBEAT));
  EXPECT_EQ(kiwi_co_cob_node(0x77F), 127);
  EXPECT_EQ(kiwi_co_cob_function(0x081), static_cast<uint32_t>(KIWI_CO_COB_EMCY));
}

TEST(Protocol, RoundingAndSaturation) {
  EXPECT_EQ(kiwi_co_round_sat_i32(1e10f), std::numeric_limits<int32_t>::max());
  EXPECT_EQ(kiwi_co_round_sat_i32(-1e10f), std::numeric_limits<int32_t>::min());
  EXPECT_EQ(kiwi_co_round_sat_i32(1.49f), 1);
  EXPECT_EQ(kiwi_co_round_sat_i32(-1.5f), -2);
  EXPECT_EQ(kiwi_co_round_sat_i32(NAN), 0);
  EXPECT_EQ(kiwi_co_round_sat_i16(40000.0f), 32767);
  EXPECT_EQ(kiwi_co_round_sat_i16(-40000.0f), -32768);
  EXPECT_EQ(kiwi_co_round_sat_i16(-12.6f), -13);
  EXPECT_EQ(kiwi_co_round_sat_u16(-3.0f), 0u);
  EXPECT_EQ(kiwi_co_round_sat_u16(70000.0f), 65535u);
  EXPECT_EQ(kiwi_co_round_sat_u16(25199.6f), 25200u);
  EXPECT_EQ(kiwi_co_u16_to_i16(0x8000), -32768);
  EXPECT_EQ(kiwi_co_u32_to_i32(0xFFFFFFFFu), -1);
}

TEST(Protocol, ControlwordCommands) {
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x0006), KIWI_CO402_CMD_SHUTDOWN);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x000E), KIWI_CO402_CMD_SHUTDOWN);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x0007), KIWI_CO402_CMD_SWITCH_ON);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x000F), KIWI_CO402_CMD_ENABLE_OPERATION);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x0000), KIWI_CO402_CMD_DISABLE_VOLTAGE);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x000D), KIWI_CO402_CMD_DISABLE_VOLTAGE);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x0002), KIWI_CO402_CMD_QUICK_STOP);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x000B), KIWI_CO402_CMD_QUICK_STOP);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x0080), KIWI_CO402_CMD_FAULT_RESET);
  EXPECT_EQ(kiwi_co402_command_from_controlword(0x008F), KIWI_CO402_CMD_FAULT_RESET);
}

// Full CiA 402 transition table: every state x every command.
TEST(Protocol, Cia402TransitionTable) {
  using St = kiwi_co402_state_t;
  const St NR = KIWI_CO402_NOT_READY_TO_SWITCH_ON, SOD = KIWI_CO402_SWITCH_ON_DISABLED,
           RTSO = KIWI_CO402_READY_TO_SWITCH_ON, SO = KIWI_CO402_SWITCHED_ON,
           OE = KIWI_CO402_OPERATION_ENABLED, QS = KIWI_CO402_QUICK_STOP_ACTIVE,
           FRA = KIWI_CO402_FAULT_REACTION_ACTIVE, F = KIWI_CO402_FAULT;
  const St states[] = {NR, SOD, RTSO, SO, OE, QS, FRA, F};
  const kiwi_co402_command_t cmds[] = {KIWI_CO402_CMD_NONE,          KIWI_CO402_CMD_SHUTDOWN,
                                       KIWI_CO402_CMD_SWITCH_ON,     KIWI_CO402_CMD_ENABLE_OPERATION,
                                       KIWI_CO402_CMD_DISABLE_VOLTAGE, KIWI_CO402_CMD_QUICK_STOP,
                                       KIWI_CO402_CMD_FAULT_RESET};
  // rows: states; columns: NONE, SHUTDOWN, SWITCH_ON, ENABLE_OP, DISABLE_V, QUICK_STOP, RESET
  const St expected[8][7] = {
      {NR, NR, NR, NR, NR, NR, NR},
      {SOD, RTSO, SOD, SOD, SOD, SOD, SOD},
      {RTSO, RTSO, SO, OE, SOD, SOD, RTSO},
      {SO, RTSO, SO, OE, SOD, SOD, SO},
      {OE, RTSO, SO, OE, SOD, QS, OE},
      {QS, QS, QS, OE, SOD, QS, QS},
      {FRA, FRA, FRA, FRA, FRA, FRA, FRA},
      {F, F, F, F, F, F, SOD},
  };
  for (int s = 0; s < 8; ++s)
    for (int c = 0; c < 7; ++c)
      EXPECT_EQ(kiwi_co402_next_state(states[s], cmds[c]), expected[s][c]) << "state " << s << " cmd " << c;
}

TEST(Protocol, StatuswordCodingRoundTrip) {
  const uint16_t expected_bits[] = {0x0000, 0x0040, 0x0021, 0x0023, 0x0027, 0x0007, 0x000F, 0x0008};
  for (int s = 0; s <= KIWI_CO402_FAULT; ++s) {
    const auto st = static_cast<kiwi_co402_state_t>(s);
    const uint16_t bits = kiwi_co402_statusword_state_bits(st);
    EXPECT_EQ(bits, expected_bits[s]);
    // bits outside the state mask must not change the decoded state
    EXPECT_EQ(kiwi_co402_state_from_statusword(static_cast<uint16_t>(bits | 0x1E90)), st);
  }
}

// The amplifier's SDO server and object dictionary on the running firmware (SimAmplifier):
// exact response frames of expedited and segmented transfers, every abort code, the NMT
// state restrictions, CiA 301 dynamic PDO mapping end to end, 0x1017's heartbeat period,
// 0x1003's error history, and that an aborted SDO leaves the drive as it was.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "kiwi_protocol/kiwi_sdo.h"
#include "kiwi_servo/kiwi_od.h"
#include "sim_amplifier.h"

using kiwi_test::SimAmplifier;

namespace {

constexpr uint8_t kNode = 1;

void expect_frame(const kiwi_can_frame_t &f, uint32_t id, std::initializer_list<uint8_t> bytes) {
  EXPECT_EQ(f.id, id);
  ASSERT_EQ(f.dlc, 8u);
  int i = 0;
  for (uint8_t b : bytes) EXPECT_EQ(f.data[i++], b) << "byte " << (i - 1);
}

// The one SDO response the amplifier sent for the last request.
kiwi_can_frame_t send(SimAmplifier &a, const kiwi_can_frame_t &request) {
  a.tx.clear();
  a.receive(request);
  const auto r = a.frames_with_id(0x580 + a.config.node_id);
  EXPECT_EQ(r.size(), 1u) << "responses to request 0x" << std::hex << int(request.data[0]);
  return r.empty() ? kiwi_can_frame_t{} : r.back();
}

struct Result {
  uint32_t abort_code = 0;  // 0 = success
  uint32_t value = 0;
};

Result upload(SimAmplifier &a, uint16_t index, uint8_t sub) {
  kiwi_can_frame_t f;
  kiwi_sdo_encode_upload_initiate(&f, a.config.node_id, index, sub);
  const kiwi_can_frame_t r = send(a, f);
  kiwi_sdo_msg_t m{};
  Result out;
  EXPECT_EQ(kiwi_sdo_decode_response(&r, a.config.node_id, &m), KIWI_CO_OK);
  if (m.kind == KIWI_SDO_ABORT) {
    out.abort_code = m.abort_code;
    EXPECT_EQ(m.index, index);
    EXPECT_EQ(m.subindex, sub);
    return out;
  }
  EXPECT_EQ(m.kind, KIWI_SDO_RESP_UPLOAD_INITIATE);
  EXPECT_EQ(m.expedited, 1u);
  EXPECT_EQ(m.index, index);
  EXPECT_EQ(m.subindex, sub);
  out.value = kiwi_sdo_expedited_value(&m);
  return out;
}

uint32_t download(SimAmplifier &a, uint16_t index, uint8_t sub, uint32_t value, uint8_t len) {
  uint8_t data[4];
  for (int i = 0; i < 4; ++i) data[i] = static_cast<uint8_t>(value >> (8 * i));
  kiwi_can_frame_t f;
  kiwi_sdo_encode_download_expedited(&f, a.config.node_id, index, sub, data, len);
  const kiwi_can_frame_t r = send(a, f);
  kiwi_sdo_msg_t m{};
  EXPECT_EQ(kiwi_sdo_decode_response(&r, a.config.node_id, &m), KIWI_CO_OK);
  if (m.kind == KIWI_SDO_ABORT) {
    EXPECT_EQ(m.index, index);
    EXPECT_EQ(m.subindex, sub);
    return m.abort_code;
  }
  EXPECT_EQ(m.kind, KIWI_SDO_RESP_DOWNLOAD_INITIATE);
  EXPECT_EQ(m.index, index);
  EXPECT_EQ(m.subindex, sub);
  return 0;
}

uint32_t bits(float x) {
  uint32_t u;
  std::memcpy(&u, &x, 4);
  return u;
}

// CiA 301's remapping procedure for one PDO; returns the first abort code (0 = all done).
uint32_t remap(SimAmplifier &a, uint16_t comm_index, uint16_t map_index, uint32_t cob_id,
               const std::vector<uint32_t> &entries) {
  uint32_t rc = download(a, comm_index, 1, cob_id | 0x80000000u, 4);  // 1: not valid
  if (rc == 0) rc = download(a, map_index, 0, 0, 1);                    // 2: count 0
  for (size_t i = 0; rc == 0 && i < entries.size(); ++i)               // 3: entries
    rc = download(a, map_index, static_cast<uint8_t>(i + 1), entries[i], 4);
  if (rc == 0) rc = download(a, map_index, 0, static_cast<uint32_t>(entries.size()), 1);  // 4: count
  if (rc == 0) rc = download(a, comm_index, 1, cob_id, 4);                                 // 5: valid
  return rc;
}

}  // namespace

TEST(SdoServer, ExpeditedUploadEachSize) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  kiwi_can_frame_t f;
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1000, 0);
  expect_frame(send(a, f), 0x581, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});  // u32
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1017, 0);
  expect_frame(send(a, f), 0x581, {0x4B, 0x17, 0x10, 0x00, 100, 0x00, 0x00, 0x00});  // u16
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1001, 0);
  expect_frame(send(a, f), 0x581, {0x4F, 0x01, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00});  // u8
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x6061, 0);
  expect_frame(send(a, f), 0x581, {0x4F, 0x61, 0x60, 0x00, 9, 0x00, 0x00, 0x00});    // i8: csv
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1018, 1);
  expect_frame(send(a, f), 0x581, {0x43, 0x18, 0x10, 0x01, 0x49, 0x57, 0x49, 0x4B});  // "KIWI"
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1A00, 2);
  expect_frame(send(a, f), 0x581, {0x43, 0x00, 0x1A, 0x02, 0x10, 0x00, 0x04, 0x20});  // 0x20040010
  EXPECT_EQ(upload(a, 0x6041, 0).value, kiwi_servo_statusword(&a.servo));
  EXPECT_EQ(upload(a, 0x2010, 2).value, bits(0.1f));
  EXPECT_EQ(upload(a, 0x1014, 0).value, 0x81u);
  EXPECT_EQ(upload(a, 0x1400, 1).value, 0x201u);
  EXPECT_EQ(upload(a, 0x6502, 0).value, 0x180u);
}

TEST(SdoServer, IdentityFromTheConfig) {
  SimAmplifier a(3);
  a.config.product_code = 0x1234;
  a.config.revision_number = 0x00020003;
  a.config.serial_number = 987654;
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  EXPECT_EQ(upload(a, 0x1018, 0).value, 4u);
  EXPECT_EQ(upload(a, 0x1018, 1).value, 0x4B495749u);
  EXPECT_EQ(upload(a, 0x1018, 2).value, 0x1234u);
  EXPECT_EQ(upload(a, 0x1018, 3).value, 0x00020003u);
  EXPECT_EQ(upload(a, 0x1018, 4).value, 987654u);
  EXPECT_EQ(upload(a, 0x1014, 0).value, 0x83u);
}

TEST(SdoServer, ExpeditedDownloadEachSize) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  const uint8_t u8[1] = {5}, u16[2] = {0x32, 0x00}, u32[4] = {0x85, 0x00, 0x00, 0x00};
  kiwi_can_frame_t f;
  kiwi_sdo_encode_download_expedited(&f, kNode, 0x1801, 2, u8, 1);
  expect_frame(f, 0x601, {0x2F, 0x01, 0x18, 0x02, 5, 0, 0, 0});
  expect_frame(send(a, f), 0x581, {0x60, 0x01, 0x18, 0x02, 0, 0, 0, 0});
  EXPECT_EQ(upload(a, 0x1801, 2).value, 5u);
  kiwi_sdo_encode_download_expedited(&f, kNode, 0x1017, 0, u16, 2);
  expect_frame(send(a, f), 0x581, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(upload(a, 0x1017, 0).value, 50u);
  kiwi_sdo_encode_download_expedited(&f, kNode, 0x1014, 0, u32, 4);
  expect_frame(send(a, f), 0x581, {0x60, 0x14, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(upload(a, 0x1014, 0).value, 0x85u);
  // e = 1 without size: the server takes the object's size from the first bytes
  kiwi_can_frame_t raw{};
  raw.id = 0x601;
  raw.dlc = 8;
  const uint8_t bytes[8] = {0x22, 0x17, 0x10, 0x00, 0x19, 0x00, 0xEE, 0xEE};
  std::memcpy(raw.data, bytes, 8);
  expect_frame(send(a, raw), 0x581, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(upload(a, 0x1017, 0).value, 25u);
  // i8 in Operational: mode of operation
  a.nmt(KIWI_CO_NMT_START, kNode);
  EXPECT_EQ(download(a, 0x6060, 0, static_cast<uint8_t>(KIWI_CO_MODE_CSP), 1), 0u);
  EXPECT_EQ(upload(a, 0x6061, 0).value, 8u);
  // REAL32 gain
  EXPECT_EQ(download(a, 0x2010, 2, bits(0.25f), 4), 0u);
  EXPECT_FLOAT_EQ(a.servo.config.velocity_gains.kp, 0.25f);
}

TEST(SdoServer, SegmentedUploadOfTheDeviceName) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  kiwi_can_frame_t f;
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1008, 0);
  expect_frame(send(a, f), 0x581, {0x41, 0x08, 0x10, 0x00, 10, 0, 0, 0});
  kiwi_sdo_encode_upload_segment_request(&f, kNode, 0);
  expect_frame(f, 0x601, {0x60, 0, 0, 0, 0, 0, 0, 0});
  expect_frame(send(a, f), 0x581, {0x00, 'k', 'i', 'w', 'i', '_', 's', 'e'});
  kiwi_sdo_encode_upload_segment_request(&f, kNode, 1);
  expect_frame(send(a, f), 0x581, {0x19, 'r', 'v', 'o', 0, 0, 0, 0});  // t = 1, n = 4, last
  // done: another segment request is out of protocol
  kiwi_sdo_encode_upload_segment_request(&f, kNode, 0);
  expect_frame(send(a, f), 0x581, {0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05});

  // 0x100A is 23 bytes: 7 + 7 + 7 + 2, toggles 0 1 0 1
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x100A, 0);
  kiwi_can_frame_t r = send(a, f);
  kiwi_sdo_msg_t m{};
  ASSERT_EQ(kiwi_sdo_decode_response(&r, kNode, &m), KIWI_CO_OK);
  ASSERT_EQ(m.kind, KIWI_SDO_RESP_UPLOAD_INITIATE);
  ASSERT_EQ(m.expedited, 0u);
  std::string text;
  for (uint8_t toggle = 0;; toggle ^= 1) {
    kiwi_sdo_encode_upload_segment_request(&f, kNode, toggle);
    r = send(a, f);
    ASSERT_EQ(kiwi_sdo_decode_response(&r, kNode, &m), KIWI_CO_OK);
    ASSERT_EQ(m.kind, KIWI_SDO_RESP_UPLOAD_SEGMENT);
    EXPECT_EQ(m.toggle, toggle);
    text.append(reinterpret_cast<const char *>(m.data), m.len);
    if (m.last) break;
    ASSERT_LT(text.size(), 100u);
  }
  EXPECT_EQ(text, "kiwi_servo firmware 1.1");
}

TEST(SdoServer, SegmentedUploadToggleError) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  kiwi_can_frame_t f;
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1008, 0);
  send(a, f);
  kiwi_sdo_encode_upload_segment_request(&f, kNode, 1);  // must start with 0
  expect_frame(send(a, f), 0x581, {0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05});
  // the transfer is over: the next segment request is answered with "command unknown"
  kiwi_sdo_encode_upload_segment_request(&f, kNode, 0);
  expect_frame(send(a, f), 0x581, {0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05});
  // second segment with the first segment's toggle
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1008, 0);
  send(a, f);
  kiwi_sdo_encode_upload_segment_request(&f, kNode, 0);
  send(a, f);
  expect_frame(send(a, f), 0x581, {0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05});
}

TEST(SdoServer, SegmentedDownload) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  kiwi_can_frame_t f;
  kiwi_sdo_encode_download_initiate(&f, kNode, 0x1014, 0, 4);
  expect_frame(send(a, f), 0x581, {0x60, 0x14, 0x10, 0x00, 0, 0, 0, 0});
  const uint8_t part1[3] = {0x90, 0x00, 0x00}, part2[1] = {0x00};
  kiwi_sdo_encode_download_segment(&f, kNode, 0, part1, 3, 0);
  expect_frame(send(a, f), 0x581, {0x20, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(upload(a, 0x1014, 0).value, 0x81u);  // an upload in between restarts the protocol
  kiwi_sdo_encode_download_initiate(&f, kNode, 0x1014, 0, 4);
  send(a, f);
  kiwi_sdo_encode_download_segment(&f, kNode, 0, part1, 3, 0);
  send(a, f);
  kiwi_sdo_encode_download_segment(&f, kNode, 1, part2, 1, 1);
  expect_frame(send(a, f), 0x581, {0x30, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(upload(a, 0x1014, 0).value, 0x90u);

  // without size indication, one segment
  kiwi_can_frame_t init{};
  init.id = 0x601;
  init.dlc = 8;
  init.data[0] = 0x20;
  init.data[1] = 0x17;
  init.data[2] = 0x10;
  expect_frame(send(a, init), 0x581, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  const uint8_t hb[2] = {0x2C, 0x01};
  kiwi_sdo_encode_download_segment(&f, kNode, 0, hb, 2, 1);
  expect_frame(send(a, f), 0x581, {0x20, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(upload(a, 0x1017, 0).value, 300u);
}

TEST(SdoServer, SegmentedDownloadErrors) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  kiwi_can_frame_t f;
  const uint8_t data[7] = {1, 2, 3, 4, 5, 6, 7};
  // toggle: the first segment must carry 0
  kiwi_sdo_encode_download_initiate(&f, kNode, 0x1017, 0, 2);
  send(a, f);
  kiwi_sdo_encode_download_segment(&f, kNode, 1, data, 2, 1);
  expect_frame(send(a, f), 0x581, {0x80, 0x17, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05});
  EXPECT_EQ(upload(a, 0x1017, 0).value, 100u);
  // a segment without a transfer
  kiwi_sdo_encode_download_segment(&f, kNode, 0, data, 2, 1);
  expect_frame(send(a, f), 0x581, {0x80, 0x17, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05});
  // indicated size not the object's
  kiwi_sdo_encode_download_initiate(&f, kNode, 0x1017, 0, 4);
  expect_frame(send(a, f), 0x581, {0x80, 0x17, 0x10, 0x00, 0x10, 0x00, 0x07, 0x06});
  // more data than the object holds (size not indicated)
  kiwi_can_frame_t init{};
  init.id = 0x601;
  init.dlc = 8;
  init.data[0] = 0x20;
  init.data[1] = 0x17;
  init.data[2] = 0x10;
  send(a, init);
  kiwi_sdo_encode_download_segment(&f, kNode, 0, data, 7, 1);
  expect_frame(send(a, f), 0x581, {0x80, 0x17, 0x10, 0x00, 0x10, 0x00, 0x07, 0x06});
  // fewer
  send(a, init);
  kiwi_sdo_encode_download_segment(&f, kNode, 0, data, 1, 1);
  expect_frame(send(a, f), 0x581, {0x80, 0x17, 0x10, 0x00, 0x10, 0x00, 0x07, 0x06});
  EXPECT_EQ(upload(a, 0x1017, 0).value, 100u);
  // a client abort ends the transfer silently
  send(a, init);
  kiwi_sdo_encode_abort(&f, KIWI_SDO_COB_REQUEST, kNode, 0x1017, 0, KIWI_SDO_ABORT_GENERAL);
  a.tx.clear();
  a.receive(f);
  EXPECT_TRUE(a.tx.empty());
  kiwi_sdo_encode_download_segment(&f, kNode, 0, data, 2, 1);
  expect_frame(send(a, f), 0x581, {0x80, 0x17, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05});
}

TEST(SdoServer, EveryAbortCode) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  EXPECT_EQ(upload(a, 0x2FFF, 0).abort_code, 0x06020000u);  // object does not exist
  EXPECT_EQ(download(a, 0x5000, 0, 1, 1), 0x06020000u);
  EXPECT_EQ(upload(a, 0x1018, 5).abort_code, 0x06090011u);  // subindex does not exist
  EXPECT_EQ(upload(a, 0x1017, 1).abort_code, 0x06090011u);
  EXPECT_EQ(download(a, 0x1000, 0, 0, 4), 0x06010002u);    // read only (const)
  EXPECT_EQ(download(a, 0x6041, 0, 0, 2), 0x06010002u);    // read only
  EXPECT_EQ(download(a, 0x1008, 0, 0, 4), 0x06010002u);
  EXPECT_EQ(upload(a, 0x2100, 0).abort_code, 0x06010001u);  // write only
  EXPECT_EQ(download(a, 0x1017, 0, 50, 1), 0x06070010u);   // length: u16 written with 1 byte
  EXPECT_EQ(download(a, 0x1017, 0, 50, 4), 0x06070010u);
  EXPECT_EQ(download(a, 0x1003, 0, 1, 1), 0x06090030u);    // value range: only 0 clears
  EXPECT_EQ(download(a, 0x1800, 2, 0, 1), 0x06090030u);    // transmission type 0 (acyclic)
  EXPECT_EQ(download(a, 0x1800, 2, 241, 1), 0x06090030u);
  EXPECT_EQ(download(a, 0x1400, 2, 1, 1), 0x06090030u);    // synchronous RPDO
  EXPECT_EQ(download(a, 0x2010, 1, 4, 1), 0x06090030u);    // controller type 0..3
  EXPECT_EQ(download(a, 0x2010, 2, bits(-1.0f), 4), 0x06090030u);
  EXPECT_EQ(download(a, 0x2010, 2, bits(std::nanf("")), 4), 0x06090030u);
  EXPECT_EQ(download(a, 0x1005, 0, 0x40000080u, 4), 0x06090030u);  // SYNC producer
  EXPECT_EQ(download(a, 0x1014, 0, 0x20000081u, 4), 0x06090030u);  // extended id
  EXPECT_EQ(download(a, 0x6040, 0, 6, 2), 0x08000022u);    // drive command outside Operational
  EXPECT_EQ(download(a, 0x2100, 0, 0x12345678u, 4), 0x08000020u);  // wrong signature
  a.nmt(KIWI_CO_NMT_START, kNode);
  EXPECT_EQ(download(a, 0x6060, 0, 3, 1), 0x06090030u);    // mode 3 not supported
  EXPECT_EQ(download(a, 0x1600, 0, 0, 1), 0x08000022u);    // PDO configuration outside Pre-op
  EXPECT_EQ(download(a, 0x1400, 1, 0x80000201u, 4), 0x08000022u);
  EXPECT_EQ(download(a, 0x2100, 0, KIWI_OD_RESTORE_SIGNATURE, 4), 0x08000022u);
  // block transfer / reserved specifiers
  kiwi_can_frame_t f{};
  f.id = 0x601;
  f.dlc = 8;
  f.data[0] = 0xA0;  // block upload initiate
  f.data[1] = 0x08;
  f.data[2] = 0x10;
  expect_frame(send(a, f), 0x581, {0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05});
  f.data[0] = 0xE0;
  expect_frame(send(a, f), 0x581, {0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05});
  // not an SDO: DLC other than 8, RTR, another node's id: no answer
  a.tx.clear();
  f.data[0] = 0x40;
  f.dlc = 4;
  a.receive(f);
  f.dlc = 8;
  f.flags = KIWI_CAN_FLAG_RTR;
  a.receive(f);
  f.flags = 0;
  f.id = 0x602;
  a.receive(f);
  EXPECT_TRUE(a.tx.empty());
}

TEST(SdoServer, TimeoutAbortsAStalledTransfer) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  kiwi_can_frame_t f;
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1008, 0);
  send(a, f);
  a.tx.clear();
  a.run_control_ticks(1000);  // sdo_timeout_ms = 1000: not yet
  EXPECT_TRUE(a.frames_with_id(0x581).empty());
  a.run_control_ticks(2);
  const auto r = a.frames_with_id(0x581);
  ASSERT_EQ(r.size(), 1u);
  expect_frame(r[0], 0x581, {0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05});
  kiwi_sdo_encode_upload_segment_request(&f, kNode, 0);
  expect_frame(send(a, f), 0x581, {0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05});
}

TEST(SdoServer, NmtStates) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  EXPECT_EQ(upload(a, 0x1017, 0).value, 100u);  // Pre-operational
  a.nmt(KIWI_CO_NMT_START, kNode);
  EXPECT_EQ(upload(a, 0x1017, 0).value, 100u);  // Operational
  a.nmt(KIWI_CO_NMT_STOP, kNode);
  kiwi_can_frame_t f;
  kiwi_sdo_encode_upload_initiate(&f, kNode, 0x1017, 0);
  a.tx.clear();
  a.receive(f);
  EXPECT_TRUE(a.tx.empty());  // CiA 301: no SDO in Stopped
}

TEST(SdoServer, HeartbeatPeriodFollows0x1017) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  // period between successive heartbeats, measured on the simulated time base
  auto periods_ms = [&a](int count) {
    std::vector<double> out;
    double last_us = -1;
    for (int tick = 0; tick < 5000 && static_cast<int>(out.size()) < count; ++tick) {
      a.tx.clear();
      a.run_control_ticks(1);
      if (!a.frames_with_id(0x701).empty()) {
        if (last_us >= 0) out.push_back((a.time_us_exact - last_us) / 1000.0);
        last_us = a.time_us_exact;
      }
    }
    return out;
  };
  for (double p : periods_ms(3)) EXPECT_NEAR(p, 100.0, 0.01);
  ASSERT_EQ(download(a, 0x1017, 0, 20, 2), 0u);
  const auto fast = periods_ms(5);
  ASSERT_EQ(fast.size(), 5u);
  for (double p : fast) EXPECT_NEAR(p, 20.0, 0.01);
  ASSERT_EQ(download(a, 0x1017, 0, 0, 2), 0u);  // 0: no heartbeat
  a.tx.clear();
  a.run_control_ticks(500);
  EXPECT_TRUE(a.frames_with_id(0x701).empty());
  // reset communication: back to the power-on period
  a.nmt(KIWI_CO_NMT_RESET_COMMUNICATION, kNode);
  EXPECT_EQ(upload(a, 0x1017, 0).value, 100u);
  for (double p : periods_ms(2)) EXPECT_NEAR(p, 100.0, 0.01);
}

TEST(SdoServer, ErrorHistoryRecordsEmcyCodes) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  EXPECT_EQ(upload(a, 0x1003, 0).value, 0u);
  EXPECT_EQ(upload(a, 0x603F, 0).value, 0u);
  a.bus_voltage_V = 15.0;  // under-voltage: EMCY 0x3220
  a.run_control_ticks(20);
  a.bus_voltage_V = 35.0;  // then over-voltage: 0x3210
  a.run_control_ticks(20);
  ASSERT_EQ(a.frames_with_id(0x081).size(), 2u);
  EXPECT_EQ(upload(a, 0x1003, 0).value, 2u);
  EXPECT_EQ(upload(a, 0x1003, 1).value, 0x3210u | (0x30u << 16));  // newest first, fault bits
  EXPECT_EQ(upload(a, 0x1003, 2).value, 0x3220u | (0x10u << 16));
  EXPECT_EQ(upload(a, 0x1003, 3).value, 0u);
  EXPECT_EQ(upload(a, 0x603F, 0).value, 0x3210u);
  EXPECT_EQ(upload(a, 0x1001, 0).value, 0x05u);
  EXPECT_EQ(upload(a, 0x2001, 0).value, 0x30u);
  EXPECT_EQ(download(a, 0x1003, 0, 0, 1), 0u);
  EXPECT_EQ(upload(a, 0x1003, 0).value, 0u);
  EXPECT_EQ(upload(a, 0x1003, 1).value, 0u);
  // 0x1014: EMCY on another identifier, or none
  a.bus_voltage_V = 24.0;
  a.run_control_ticks(20);
  ASSERT_EQ(download(a, 0x1014, 0, 0x0A1, 4), 0u);
  a.nmt(KIWI_CO_NMT_START, kNode);
  a.tx.clear();
  a.rpdo1(KIWI_CW_CMD_FAULT_RESET);
  ASSERT_EQ(a.frames_with_id(0x0A1).size(), 1u);  // the "no error" EMCY
  EXPECT_EQ(upload(a, 0x603F, 0).value, 0u);
}

TEST(SdoServer, DefaultMappingIsTodaysFrames) {
  SimAmplifier a(2);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  const std::vector<std::pair<uint16_t, std::vector<uint32_t>>> maps = {
      {0x1600, {0x60400010, 0x60FF0020, 0x60600008}},
      {0x1601, {0x607A0020, 0x60B10020}},
      {0x1602, {0x60B20010, 0x60E00010, 0x60E10010}},
      {0x1A00, {0x60640020, 0x20040010, 0x60410010}},
      {0x1A01, {0x20020010, 0x20050010, 0x20010010, 0x20030010}}};
  for (const auto &m : maps) {
    EXPECT_EQ(upload(a, m.first, 0).value, m.second.size()) << std::hex << m.first;
    for (size_t i = 0; i < m.second.size(); ++i)
      EXPECT_EQ(upload(a, m.first, static_cast<uint8_t>(i + 1)).value, m.second[i]) << std::hex << m.first;
  }
  EXPECT_EQ(upload(a, 0x1400, 1).value, 0x202u);
  EXPECT_EQ(upload(a, 0x1401, 1).value, 0x302u);
  EXPECT_EQ(upload(a, 0x1402, 1).value, 0x402u);
  EXPECT_EQ(upload(a, 0x1800, 1).value, 0x182u);
  EXPECT_EQ(upload(a, 0x1801, 1).value, 0x282u);
  EXPECT_EQ(upload(a, 0x1005, 0).value, 0x80u);
}

TEST(SdoServer, Cia402ActualValuesAre32BitsAndThe16BitFormsAreManufacturerObjects) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.nmt(KIWI_CO_NMT_START, kNode);
  a.rpdo1(KIWI_CW_CMD_SHUTDOWN);
  a.rpdo1(KIWI_CW_CMD_SWITCH_ON);
  a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION);
  for (int k = 0; k < 300; ++k) {
    a.rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, -15000);
    a.run_control_ticks(1);
  }
  const float w_rad_s = kiwi_servo_velocity_rad_s(&a.servo);
  ASSERT_NEAR(w_rad_s, -15.0f, 0.5f);
  // the expedited upload's command byte tells the size: 0x43 four bytes, 0x4B two
  auto command_byte = [&a](uint16_t index) {
    kiwi_can_frame_t f;
    kiwi_sdo_encode_upload_initiate(&f, kNode, index, 0);
    return send(a, f).data[0];
  };
  EXPECT_EQ(command_byte(0x606C), 0x43u);
  EXPECT_EQ(command_byte(0x2004), 0x4Bu);
  EXPECT_EQ(command_byte(0x6079), 0x43u);
  EXPECT_EQ(command_byte(0x2005), 0x4Bu);
  const auto v32 = upload(a, 0x606C, 0);
  EXPECT_EQ(v32.abort_code, 0u);
  EXPECT_EQ(kiwi_co_u32_to_i32(v32.value), kiwi_co_round_sat_i32(w_rad_s * 1000.0f));
  EXPECT_NEAR(kiwi_co_u32_to_i32(v32.value), -15000, 500);  // mrad/s, the unit of 0x60FF
  EXPECT_EQ(kiwi_co_u16_to_i16(static_cast<uint16_t>(upload(a, 0x2004, 0).value)),
            kiwi_co_round_sat_i16(w_rad_s * 10.0f));
  const auto u32 = upload(a, 0x6079, 0);
  EXPECT_EQ(u32.value, upload(a, 0x2005, 0).value);  // below 65.535 V both forms agree
  EXPECT_NEAR(static_cast<double>(u32.value), 24000.0, 500.0);
}

TEST(SdoServer, RemapRpdo1AndTpdo1EndToEnd) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  // CiA 402's csv layout: RPDO1 controlword + target velocity (6 bytes); TPDO1 statusword +
  // velocity actual (INTEGER32, mrad/s like 0x60FF); TPDO2 position actual
  ASSERT_EQ(remap(a, 0x1400, 0x1600, 0x201, {0x60400010, 0x60FF0020}), 0u);
  ASSERT_EQ(remap(a, 0x1800, 0x1A00, 0x181, {0x60410010, 0x606C0020}), 0u);
  ASSERT_EQ(remap(a, 0x1801, 0x1A01, 0x281, {0x60640020}), 0u);
  EXPECT_EQ(download(a, 0x6060, 0, KIWI_CO_MODE_CSV, 1), 0u);  // the mode by SDO in Pre-operational
  EXPECT_EQ(upload(a, 0x1600, 0).value, 2u);
  EXPECT_EQ(upload(a, 0x1A00, 2).value, 0x606C0020u);
  a.nmt(KIWI_CO_NMT_START, kNode);

  auto rpdo = [&a](uint16_t controlword, int32_t velocity_mrad_s) {
    kiwi_can_frame_t f{};
    f.id = 0x201;
    f.dlc = 6;
    kiwi_co_put_u16(&f.data[0], controlword);
    kiwi_co_put_u32(&f.data[2], static_cast<uint32_t>(velocity_mrad_s));
    a.receive(f);
  };
  // today's 7-byte RPDO1 no longer matches the mapping: ignored
  a.rpdo1(KIWI_CW_CMD_SHUTDOWN);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
  rpdo(KIWI_CW_CMD_SHUTDOWN, 0);
  rpdo(KIWI_CW_CMD_SWITCH_ON, 0);
  rpdo(KIWI_CW_CMD_ENABLE_OPERATION, 0);
  ASSERT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED);
  for (int k = 0; k < 300; ++k) {  // 0.3 s at 20 rad/s, the stream feeds the watchdog
    rpdo(KIWI_CW_CMD_ENABLE_OPERATION, 20000);
    a.run_control_ticks(1);
  }
  ASSERT_EQ(kiwi_servo_fault_bits(&a.servo), 0u);
  EXPECT_NEAR(kiwi_servo_velocity_rad_s(&a.servo), 20.0f, 0.5f);

  a.tx.clear();
  a.sync();
  const auto t1 = a.frames_with_id(0x181);
  ASSERT_EQ(t1.size(), 1u);
  ASSERT_EQ(t1[0].dlc, 6u);
  EXPECT_EQ(kiwi_co_get_u16(&t1[0].data[0]), kiwi_servo_statusword(&a.servo));
  EXPECT_EQ(kiwi_co_get_u16(&t1[0].data[0]) & 0x6Fu, 0x27u);  // Operation enabled
  EXPECT_EQ(kiwi_co_u32_to_i32(kiwi_co_get_u32(&t1[0].data[2])),
            kiwi_co_round_sat_i32(kiwi_servo_velocity_rad_s(&a.servo) * 1000.0f));
  EXPECT_NEAR(kiwi_co_u32_to_i32(kiwi_co_get_u32(&t1[0].data[2])), 20000, 500);  // mrad/s
  const auto t2 = a.frames_with_id(0x281);
  ASSERT_EQ(t2.size(), 1u);
  ASSERT_EQ(t2[0].dlc, 4u);
  EXPECT_EQ(kiwi_co_u32_to_i32(kiwi_co_get_u32(&t2[0].data[0])), kiwi_servo_position_inc(&a.servo));
  EXPECT_GT(kiwi_servo_position_inc(&a.servo), 3000);  // ~5.5 rad travelled

  // reset communication brings today's mapping back
  a.nmt(KIWI_CO_NMT_RESET_COMMUNICATION, kNode);
  EXPECT_EQ(upload(a, 0x1600, 0).value, 3u);
  EXPECT_EQ(upload(a, 0x1A00, 1).value, 0x60640020u);
}

TEST(SdoServer, RemapRpdoToARemappedIdentifierAndMoreObjects) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  // RPDO2 carries controlword + mode + target position on 0x351; RPDO1 switched off
  ASSERT_EQ(download(a, 0x1400, 1, 0x80000201u, 4), 0u);
  ASSERT_EQ(remap(a, 0x1401, 0x1601, 0x351, {0x60400010, 0x60600008, 0x607A0020}), 0u);
  a.nmt(KIWI_CO_NMT_START, kNode);
  auto rpdo = [&a](uint16_t cw, int32_t target) {
    kiwi_can_frame_t f{};
    f.id = 0x351;
    f.dlc = 7;
    kiwi_co_put_u16(&f.data[0], cw);
    f.data[2] = KIWI_CO_MODE_CSP;
    kiwi_co_put_u32(&f.data[3], static_cast<uint32_t>(target));
    a.receive(f);
  };
  a.rpdo1(KIWI_CW_CMD_SHUTDOWN);  // 0x201 not valid: ignored
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
  rpdo(KIWI_CW_CMD_SHUTDOWN, 0);
  rpdo(KIWI_CW_CMD_ENABLE_OPERATION, 0);
  ASSERT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED);
  EXPECT_EQ(a.servo.mode_of_operation, KIWI_CO_MODE_CSP);
  for (int k = 1; k <= 400; ++k) {  // ramp to 400 inc
    rpdo(KIWI_CW_CMD_ENABLE_OPERATION, k);
    a.run_control_ticks(1);
  }
  for (int k = 0; k < 300; ++k) {
    rpdo(KIWI_CW_CMD_ENABLE_OPERATION, 400);
    a.run_control_ticks(1);
  }
  EXPECT_EQ(kiwi_servo_fault_bits(&a.servo), 0u);
  EXPECT_NEAR(kiwi_servo_position_inc(&a.servo), 400, 3);
}

TEST(SdoServer, RemapProcedureErrors) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  // the PDO is valid: neither entries nor count may change
  EXPECT_EQ(download(a, 0x1600, 1, 0x60400010, 4), 0x06010000u);
  EXPECT_EQ(download(a, 0x1600, 0, 0, 1), 0x06010000u);
  // a valid PDO's identifier changes only through "not valid"
  EXPECT_EQ(download(a, 0x1400, 1, 0x222, 4), 0x06090030u);
  EXPECT_EQ(download(a, 0x1400, 1, 0x20000201u, 4), 0x06090030u);  // extended
  // CiA 301's restricted identifiers: SDO, heartbeat, NMT
  EXPECT_EQ(download(a, 0x1400, 1, 0x80000601u, 4), 0x06090030u);
  EXPECT_EQ(download(a, 0x1400, 1, 0x80000701u, 4), 0x06090030u);
  EXPECT_EQ(download(a, 0x1400, 1, 0x80000000u, 4), 0x06090030u);
  ASSERT_EQ(download(a, 0x1400, 1, 0x80000201u, 4), 0u);
  // count not 0 yet
  EXPECT_EQ(download(a, 0x1600, 1, 0x60400010, 4), 0x06010000u);
  ASSERT_EQ(download(a, 0x1600, 0, 0, 1), 0u);
  EXPECT_EQ(download(a, 0x1600, 1, 0x10000020, 4), 0x06040041u);  // device type: not mappable
  EXPECT_EQ(download(a, 0x1600, 1, 0x60410010, 4), 0x06040041u);  // statusword: TPDO only
  EXPECT_EQ(download(a, 0x1600, 1, 0x60400020, 4), 0x06040041u);  // wrong length
  EXPECT_EQ(download(a, 0x1600, 1, 0x2FFF0010, 4), 0x06020000u);  // no such object
  EXPECT_EQ(download(a, 0x1A00, 1, 0x60400010, 4), 0x06010000u);  // TPDO1 still valid
  for (uint8_t sub = 1; sub <= 3; ++sub) ASSERT_EQ(download(a, 0x1600, sub, 0x60FF0020, 4), 0u);
  EXPECT_EQ(download(a, 0x1600, 0, 3, 1), 0x06040042u);  // 96 bits
  EXPECT_EQ(download(a, 0x1600, 0, 9, 1), 0x06090030u);  // at most 8 entries
  EXPECT_EQ(upload(a, 0x1600, 0).value, 0u);
  ASSERT_EQ(download(a, 0x1600, 0, 2, 1), 0u);            // 64 bits: fine
  ASSERT_EQ(download(a, 0x1400, 1, 0x201, 4), 0u);
  // 0x2100 "load": today's PDO configuration again, the rest unchanged
  ASSERT_EQ(download(a, 0x1017, 0, 30, 2), 0u);
  ASSERT_EQ(download(a, 0x2100, 0, KIWI_OD_RESTORE_SIGNATURE, 4), 0u);
  EXPECT_EQ(upload(a, 0x1600, 0).value, 3u);
  EXPECT_EQ(upload(a, 0x1600, 3).value, 0x60600008u);
  EXPECT_EQ(upload(a, 0x1017, 0).value, 30u);
}

TEST(SdoServer, TransmissionTypeAndSyncCobId) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  ASSERT_EQ(download(a, 0x1800, 2, 3, 1), 0u);  // TPDO1 on every 3rd SYNC
  ASSERT_EQ(download(a, 0x1005, 0, 0x090, 4), 0u);
  a.nmt(KIWI_CO_NMT_START, kNode);
  a.tx.clear();
  for (int k = 0; k < 6; ++k) a.sync();  // 0x080 is no SYNC any more
  EXPECT_TRUE(a.frames_with_id(0x181).empty());
  kiwi_can_frame_t sync{};
  sync.id = 0x090;
  for (int k = 0; k < 6; ++k) a.receive(sync);
  EXPECT_EQ(a.frames_with_id(0x181).size(), 2u);
  EXPECT_EQ(a.frames_with_id(0x281).size(), 6u);
}

TEST(SdoServer, AbortedSdoLeavesTheDriveStateUnchanged) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  a.enable();
  a.stream(0.1, KIWI_CW_CMD_ENABLE_OPERATION, 10000);
  ASSERT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED);
  const uint16_t statusword = kiwi_servo_statusword(&a.servo);
  // controlword "disable voltage" (0x0000) in every way that aborts
  EXPECT_EQ(download(a, 0x6040, 0, 0, 1), 0x06070010u);  // wrong length
  EXPECT_EQ(download(a, 0x6040, 0, 0, 4), 0x06070010u);
  EXPECT_EQ(download(a, 0x6040, 1, 0, 2), 0x06090011u);
  kiwi_can_frame_t f;
  const uint8_t zero[2] = {0, 0};
  kiwi_sdo_encode_download_initiate(&f, kNode, 0x6040, 0, 2);
  send(a, f);
  kiwi_sdo_encode_download_segment(&f, kNode, 1, zero, 2, 1);  // toggle error
  send(a, f);
  kiwi_sdo_encode_download_initiate(&f, kNode, 0x6040, 0, 2);
  send(a, f);
  kiwi_sdo_encode_abort(&f, KIWI_SDO_COB_REQUEST, kNode, 0x6040, 0, KIWI_SDO_ABORT_GENERAL);
  a.receive(f);
  kiwi_sdo_encode_download_segment(&f, kNode, 0, zero, 2, 1);  // after the client's abort
  send(a, f);
  kiwi_sdo_encode_download_initiate(&f, kNode, 0x6040, 0, 2);  // stalled until the timeout
  send(a, f);
  a.stream(1.1, KIWI_CW_CMD_ENABLE_OPERATION, 10000);
  EXPECT_EQ(download(a, 0x6060, 0, 7, 1), 0x06090030u);  // mode out of range
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_OPERATION_ENABLED);
  EXPECT_EQ(a.servo.mode_of_operation, KIWI_CO_MODE_CSV);
  EXPECT_EQ(kiwi_servo_statusword(&a.servo), statusword);
  EXPECT_NEAR(kiwi_servo_velocity_rad_s(&a.servo), 10.0f, 0.5f);
  // and a successful SDO write of the controlword is a command like the RPDO's
  EXPECT_EQ(download(a, 0x6040, 0, KIWI_CW_CMD_DISABLE_VOLTAGE, 2), 0u);
  EXPECT_EQ(kiwi_servo_drive_state(&a.servo), KIWI_CO402_SWITCH_ON_DISABLED);
  EXPECT_EQ(upload(a, 0x6040, 0).value, 0u);
}

TEST(SdoServer, GainsWrittenBySdoActAndResetNodeRestoresThem) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  ASSERT_EQ(download(a, 0x2010, 1, KIWI_SERVO_CTRL_P, 1), 0u);
  ASSERT_EQ(download(a, 0x2010, 2, bits(0.05f), 4), 0u);
  a.enable();
  a.motor.params().load_torque_Nm = 0.03;  // 1 A
  a.stream(1.0, KIWI_CW_CMD_ENABLE_OPERATION, 30000);
  // P only: the steady error is load / kp = 1 A / 0.05 A per rad/s = 20 rad/s
  EXPECT_NEAR(kiwi_servo_velocity_rad_s(&a.servo), 10.0f, 0.5f);
  a.nmt(KIWI_CO_NMT_RESET_NODE, kNode);
  EXPECT_EQ(upload(a, 0x2010, 1).value, static_cast<uint32_t>(KIWI_SERVO_CTRL_PI));
  EXPECT_EQ(upload(a, 0x2010, 2).value, bits(0.1f));
}

TEST(ObjectDictionary, TableIsSortedAndConsistent) {
  uint16_t n = 0;
  const kiwi_od_entry_t *t = kiwi_od_table(&n);
  ASSERT_GT(n, 100u);
  for (uint16_t i = 0; i < n; ++i) {
    const kiwi_od_entry_t &e = t[i];
    if (i > 0) {
      const uint32_t prev = (static_cast<uint32_t>(t[i - 1].index) << 8) | t[i - 1].subindex;
      EXPECT_LT(prev, (static_cast<uint32_t>(e.index) << 8) | e.subindex) << std::hex << e.index;
    }
    EXPECT_NE(e.name, nullptr);
    EXPECT_EQ(e.data_type == KIWI_OD_TYPE_VISIBLE_STRING, e.text != nullptr) << std::hex << e.index;
    EXPECT_EQ(kiwi_od_find(e.index, e.subindex, nullptr), &e);
    if (e.flags & (KIWI_OD_FLAG_RPDO | KIWI_OD_FLAG_TPDO)) {
      EXPECT_GT(kiwi_od_type_size(e.data_type), 0u) << std::hex << e.index;
    }
    if (e.flags & KIWI_OD_FLAG_RPDO) {
      EXPECT_EQ(e.access, KIWI_OD_RW) << std::hex << e.index;
    }
    if (e.object_type != KIWI_OD_OBJECT_VAR && e.subindex == 0) {  // sub 0 = the highest subindex
      EXPECT_TRUE(e.var == KIWI_OD_VAR_PDO_MAP_COUNT || e.var == KIWI_OD_VAR_ERROR_COUNT ||
                  kiwi_od_find(e.index, static_cast<uint8_t>(e.default_value), nullptr) != nullptr)
          << std::hex << e.index;
    }
  }
  int exists = 0;
  EXPECT_EQ(kiwi_od_find(0x1018, 9, &exists), nullptr);
  EXPECT_EQ(exists, 1);
  EXPECT_EQ(kiwi_od_find(0x1019, 0, &exists), nullptr);
  EXPECT_EQ(exists, 0);
}

// Every readable value of a fresh default-config amplifier is the table's default, so the
// EDS (written from the table) tells a tool the truth. Measurements are the exception.
TEST(ObjectDictionary, DefaultsMatchAFreshAmplifier) {
  SimAmplifier a(5);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  uint16_t n = 0;
  const kiwi_od_entry_t *t = kiwi_od_table(&n);
  int compared = 0;
  for (uint16_t i = 0; i < n; ++i) {
    const kiwi_od_entry_t &e = t[i];
    if (e.access == KIWI_OD_WO || e.data_type == KIWI_OD_TYPE_VISIBLE_STRING) continue;
    if ((e.flags & KIWI_OD_FLAG_TPDO) && e.var != KIWI_OD_VAR_MODE_DISPLAY) continue;  // measurements
    const uint32_t expected = e.default_value + ((e.flags & KIWI_OD_FLAG_NODE_ID) ? 5u : 0u);
    const uint32_t mask = kiwi_od_type_size(e.data_type) == 4 ? 0xFFFFFFFFu
                          : (1u << (8 * kiwi_od_type_size(e.data_type))) - 1u;
    const Result r = upload(a, e.index, e.subindex);
    EXPECT_EQ(r.abort_code, 0u) << std::hex << e.index << " sub " << int(e.subindex);
    EXPECT_EQ(r.value, expected & mask) << std::hex << e.index << " sub " << int(e.subindex);
    ++compared;
  }
  EXPECT_GT(compared, 80);
}

TEST(SdoServer, HeartbeatPeriodMustFitUnsigned16) {
  SimAmplifier a(kNode);
  a.config.heartbeat_period_ms = 65536;
  EXPECT_EQ(a.init(), KIWI_SERVO_ERR_CONFIG);
  a.config.heartbeat_period_ms = 65535;
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  EXPECT_EQ(upload(a, 0x1017, 0).value, 65535u);
}

// CiA 301 transmission type n (1..240) in 0x1801:02: TPDO2 on every n-th SYNC, counted from
// the first SYNC after entering Operational (SYNC numbers 5, 10, 15, 20 for n = 5), TPDO1
// (type 1) on every SYNC; a new Operational run counts again from its first SYNC.
TEST(SdoServer, Tpdo2TransmissionTypeNIsEveryNthSyncFromOperational) {
  SimAmplifier a(kNode);
  ASSERT_EQ(a.init(), KIWI_SERVO_OK);
  EXPECT_EQ(upload(a, 0x1801, 2).value, 1u);  // power-on default: every SYNC
  EXPECT_EQ(download(a, 0x1801, 2, 0, 1), 0x06090030u);    // 0: acyclic, not supported
  EXPECT_EQ(download(a, 0x1801, 2, 241, 1), 0x06090030u);  // 241..251 reserved
  ASSERT_EQ(download(a, 0x1801, 2, 5, 1), 0u);
  EXPECT_EQ(upload(a, 0x1801, 2).value, 5u);
  a.sync();  // Pre-operational: no PDO, and not counted
  a.sync();
  auto run = [&a](int syncs, std::vector<int>& tpdo1_at, std::vector<int>& tpdo2_at) {
    for (int k = 1; k <= syncs; ++k) {
      a.tx.clear();
      a.sync();
      if (!a.frames_with_id(0x180 + kNode).empty()) tpdo1_at.push_back(k);
      if (!a.frames_with_id(0x280 + kNode).empty()) tpdo2_at.push_back(k);
      EXPECT_LE(a.frames_with_id(0x280 + kNode).size(), 1u);
    }
  };
  a.nmt(KIWI_CO_NMT_START, kNode);
  std::vector<int> t1, t2;
  run(23, t1, t2);
  EXPECT_EQ(t1.size(), 23u);
  EXPECT_EQ(t2, (std::vector<int>{5, 10, 15, 20}));
  EXPECT_EQ(download(a, 0x1801, 2, 2, 1), 0x08000022u);  // only in Pre-operational
  // Pre-operational after 3 SYNCs of the next period, then Operational again: 5, 10 again.
  a.nmt(KIWI_CO_NMT_ENTER_PRE_OPERATIONAL, kNode);
  a.nmt(KIWI_CO_NMT_START, kNode);
  t1.clear();
  t2.clear();
  run(12, t1, t2);
  EXPECT_EQ(t1.size(), 12u);
  EXPECT_EQ(t2, (std::vector<int>{5, 10}));
  // NMT start while Operational is no new run: the count goes on (11, 12 done; 15 next).
  a.nmt(KIWI_CO_NMT_START, kNode);
  t2.clear();
  run(3, t1, t2);
  EXPECT_EQ(t2, (std::vector<int>{3}));
  // Reset communication restores the power-on type 1 (tpdo2_sync_divider).
  a.nmt(KIWI_CO_NMT_RESET_COMMUNICATION, kNode);
  EXPECT_EQ(upload(a, 0x1801, 2).value, 1u);
}

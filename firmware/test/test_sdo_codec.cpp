// SDO frame codec of include/kiwi_protocol/kiwi_sdo.h, both client and server side: exact
// bytes of every frame type (CiA 301 §7.2.4.3), round trips and rejections.
#include <gtest/gtest.h>

#include <cstring>

#include "kiwi_protocol/kiwi_sdo.h"

namespace {

void expect_bytes(const kiwi_can_frame_t &f, uint32_t id, std::initializer_list<uint8_t> bytes) {
  EXPECT_EQ(f.id, id);
  EXPECT_EQ(f.flags, 0u);
  ASSERT_EQ(f.dlc, 8u);
  ASSERT_EQ(bytes.size(), 8u);
  int i = 0;
  for (uint8_t b : bytes) EXPECT_EQ(f.data[i++], b) << "byte " << (i - 1);
}

kiwi_can_frame_t raw(uint32_t id, std::initializer_list<uint8_t> bytes, uint8_t dlc = 8) {
  kiwi_can_frame_t f{};
  f.id = id;
  f.dlc = dlc;
  int i = 0;
  for (uint8_t b : bytes) f.data[i++] = b;
  return f;
}

}  // namespace

TEST(SdoCodec, ExpeditedDownloadEachSize) {
  const uint8_t data[4] = {0x11, 0x22, 0x33, 0x44};
  const uint8_t specifiers[5] = {0, 0x2F, 0x2B, 0x27, 0x23};  // by length 1..4
  for (uint8_t len = 1; len <= 4; ++len) {
    kiwi_can_frame_t f;
    ASSERT_EQ(kiwi_sdo_encode_download_expedited(&f, 5, 0x1017, 0x00, data, len), KIWI_CO_OK);
    expect_bytes(f, 0x605, {specifiers[len], 0x17, 0x10, 0x00, 0x11, static_cast<uint8_t>(len >= 2 ? 0x22 : 0),
                            static_cast<uint8_t>(len >= 3 ? 0x33 : 0), static_cast<uint8_t>(len >= 4 ? 0x44 : 0)});
    kiwi_sdo_msg_t m;
    ASSERT_EQ(kiwi_sdo_decode_request(&f, 5, &m), KIWI_CO_OK);
    EXPECT_EQ(m.kind, KIWI_SDO_REQ_DOWNLOAD_INITIATE);
    EXPECT_EQ(m.index, 0x1017u);
    EXPECT_EQ(m.subindex, 0u);
    EXPECT_EQ(m.expedited, 1u);
    EXPECT_EQ(m.size_indicated, 1u);
    EXPECT_EQ(m.len, len);
    EXPECT_EQ(0, std::memcmp(m.data, data, len));
  }
  kiwi_can_frame_t f;
  EXPECT_EQ(kiwi_sdo_encode_download_expedited(&f, 5, 0x1017, 0, data, 0), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_sdo_encode_download_expedited(&f, 5, 0x1017, 0, data, 5), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_sdo_encode_download_expedited(&f, 0, 0x1017, 0, data, 2), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_sdo_encode_download_expedited(&f, 1, 0x1017, 0, nullptr, 2), KIWI_CO_ERR_NULL);
  EXPECT_EQ(kiwi_sdo_encode_download_expedited(nullptr, 1, 0x1017, 0, data, 2), KIWI_CO_ERR_NULL);
}

TEST(SdoCodec, ExpeditedWithoutSizeIsFourBytes) {
  // 0x22: e = 1, s = 0 (size not indicated)
  const kiwi_can_frame_t f = raw(0x601, {0x22, 0x40, 0x60, 0x00, 0x0F, 0x00, 0xAA, 0xBB});
  kiwi_sdo_msg_t m;
  ASSERT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_OK);
  EXPECT_EQ(m.expedited, 1u);
  EXPECT_EQ(m.size_indicated, 0u);
  EXPECT_EQ(m.len, 4u);
  EXPECT_EQ(kiwi_sdo_expedited_value(&m), 0xBBAA000Fu);
}

TEST(SdoCodec, ExpeditedUploadResponseEachSize) {
  const uint8_t data[4] = {0x92, 0x01, 0x02, 0x00};
  const uint8_t specifiers[5] = {0, 0x4F, 0x4B, 0x47, 0x43};
  for (uint8_t len = 1; len <= 4; ++len) {
    kiwi_can_frame_t f;
    ASSERT_EQ(kiwi_sdo_encode_upload_expedited(&f, 3, 0x1000, 0x00, data, len), KIWI_CO_OK);
    EXPECT_EQ(f.id, 0x583u);
    EXPECT_EQ(f.data[0], specifiers[len]);
    EXPECT_EQ(f.data[1], 0x00u);
    EXPECT_EQ(f.data[2], 0x10u);
    kiwi_sdo_msg_t m;
    ASSERT_EQ(kiwi_sdo_decode_response(&f, 3, &m), KIWI_CO_OK);
    EXPECT_EQ(m.kind, KIWI_SDO_RESP_UPLOAD_INITIATE);
    EXPECT_EQ(m.expedited, 1u);
    EXPECT_EQ(m.len, len);
    EXPECT_EQ(0, std::memcmp(m.data, data, len));
  }
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_sdo_encode_upload_expedited(&f, 3, 0x1000, 0x00, data, 4), KIWI_CO_OK);
  expect_bytes(f, 0x583, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
}

TEST(SdoCodec, UploadInitiateRequestAndSegmentedResponse) {
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_sdo_encode_upload_initiate(&f, 1, 0x1008, 0x00), KIWI_CO_OK);
  expect_bytes(f, 0x601, {0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});
  kiwi_sdo_msg_t m;
  ASSERT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_REQ_UPLOAD_INITIATE);
  EXPECT_EQ(m.index, 0x1008u);

  ASSERT_EQ(kiwi_sdo_encode_upload_initiate_response(&f, 1, 0x1008, 0x00, 10), KIWI_CO_OK);
  expect_bytes(f, 0x581, {0x41, 0x08, 0x10, 0x00, 10, 0, 0, 0});
  ASSERT_EQ(kiwi_sdo_decode_response(&f, 1, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_RESP_UPLOAD_INITIATE);
  EXPECT_EQ(m.expedited, 0u);
  EXPECT_EQ(m.size_indicated, 1u);
  EXPECT_EQ(m.size, 10u);
}

TEST(SdoCodec, UploadSegments) {
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_sdo_encode_upload_segment_request(&f, 1, 0), KIWI_CO_OK);
  expect_bytes(f, 0x601, {0x60, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_EQ(kiwi_sdo_encode_upload_segment_request(&f, 1, 1), KIWI_CO_OK);
  expect_bytes(f, 0x601, {0x70, 0, 0, 0, 0, 0, 0, 0});
  kiwi_sdo_msg_t m;
  ASSERT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_REQ_UPLOAD_SEGMENT);
  EXPECT_EQ(m.toggle, 1u);

  const uint8_t text[7] = {'k', 'i', 'w', 'i', '_', 's', 'e'};
  ASSERT_EQ(kiwi_sdo_encode_upload_segment(&f, 1, 0, text, 7, 0), KIWI_CO_OK);
  expect_bytes(f, 0x581, {0x00, 'k', 'i', 'w', 'i', '_', 's', 'e'});
  ASSERT_EQ(kiwi_sdo_encode_upload_segment(&f, 1, 1, text, 3, 1), KIWI_CO_OK);
  expect_bytes(f, 0x581, {0x19, 'k', 'i', 'w', 0, 0, 0, 0});  // t = 1, n = 4, c = 1
  ASSERT_EQ(kiwi_sdo_decode_response(&f, 1, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_RESP_UPLOAD_SEGMENT);
  EXPECT_EQ(m.toggle, 1u);
  EXPECT_EQ(m.last, 1u);
  EXPECT_EQ(m.len, 3u);
  EXPECT_EQ(m.data[2], 'w');
  EXPECT_EQ(kiwi_sdo_encode_upload_segment(&f, 1, 2, text, 3, 1), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_sdo_encode_upload_segment(&f, 1, 0, text, 8, 1), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_sdo_encode_upload_segment(&f, 1, 0, nullptr, 1, 1), KIWI_CO_ERR_NULL);
  ASSERT_EQ(kiwi_sdo_encode_upload_segment(&f, 1, 0, nullptr, 0, 1), KIWI_CO_OK);  // empty last segment
  expect_bytes(f, 0x581, {0x0F, 0, 0, 0, 0, 0, 0, 0});
}

TEST(SdoCodec, SegmentedDownload) {
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_sdo_encode_download_initiate(&f, 2, 0x60FF, 0x00, 4), KIWI_CO_OK);
  expect_bytes(f, 0x602, {0x21, 0xFF, 0x60, 0x00, 4, 0, 0, 0});
  kiwi_sdo_msg_t m;
  ASSERT_EQ(kiwi_sdo_decode_request(&f, 2, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_REQ_DOWNLOAD_INITIATE);
  EXPECT_EQ(m.expedited, 0u);
  EXPECT_EQ(m.size_indicated, 1u);
  EXPECT_EQ(m.size, 4u);

  ASSERT_EQ(kiwi_sdo_encode_download_response(&f, 2, 0x60FF, 0x00), KIWI_CO_OK);
  expect_bytes(f, 0x582, {0x60, 0xFF, 0x60, 0x00, 0, 0, 0, 0});
  ASSERT_EQ(kiwi_sdo_decode_response(&f, 2, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_RESP_DOWNLOAD_INITIATE);
  EXPECT_EQ(m.index, 0x60FFu);

  const uint8_t data[4] = {1, 2, 3, 4};
  ASSERT_EQ(kiwi_sdo_encode_download_segment(&f, 2, 0, data, 4, 1), KIWI_CO_OK);
  expect_bytes(f, 0x602, {0x07, 1, 2, 3, 4, 0, 0, 0});  // t = 0, n = 3, c = 1
  ASSERT_EQ(kiwi_sdo_decode_request(&f, 2, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_REQ_DOWNLOAD_SEGMENT);
  EXPECT_EQ(m.len, 4u);
  EXPECT_EQ(m.last, 1u);
  EXPECT_EQ(m.toggle, 0u);
  ASSERT_EQ(kiwi_sdo_encode_download_segment(&f, 2, 1, data, 7 - 7, 0), KIWI_CO_OK);
  EXPECT_EQ(f.data[0], 0x1Eu);

  ASSERT_EQ(kiwi_sdo_encode_download_segment_response(&f, 2, 1), KIWI_CO_OK);
  expect_bytes(f, 0x582, {0x30, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_EQ(kiwi_sdo_decode_response(&f, 2, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_RESP_DOWNLOAD_SEGMENT);
  EXPECT_EQ(m.toggle, 1u);
  ASSERT_EQ(kiwi_sdo_encode_download_segment_response(&f, 2, 0), KIWI_CO_OK);
  EXPECT_EQ(f.data[0], 0x20u);
}

TEST(SdoCodec, AbortBothDirections) {
  kiwi_can_frame_t f;
  ASSERT_EQ(kiwi_sdo_encode_abort(&f, KIWI_SDO_COB_RESPONSE, 1, 0x1018, 0x07, KIWI_SDO_ABORT_NO_SUBINDEX),
            KIWI_CO_OK);
  expect_bytes(f, 0x581, {0x80, 0x18, 0x10, 0x07, 0x11, 0x00, 0x09, 0x06});
  kiwi_sdo_msg_t m;
  ASSERT_EQ(kiwi_sdo_decode_response(&f, 1, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_ABORT);
  EXPECT_EQ(m.index, 0x1018u);
  EXPECT_EQ(m.subindex, 7u);
  EXPECT_EQ(m.abort_code, 0x06090011u);
  ASSERT_EQ(kiwi_sdo_encode_abort(&f, KIWI_SDO_COB_REQUEST, 1, 0x1008, 0, KIWI_SDO_ABORT_TIMEOUT), KIWI_CO_OK);
  expect_bytes(f, 0x601, {0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05});
  ASSERT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_OK);
  EXPECT_EQ(m.kind, KIWI_SDO_ABORT);
  EXPECT_EQ(m.abort_code, KIWI_SDO_ABORT_TIMEOUT);
  EXPECT_EQ(kiwi_sdo_encode_abort(&f, 0x700, 1, 0, 0, 0), KIWI_CO_ERR_VALUE);
  EXPECT_STREQ(kiwi_sdo_abort_text(KIWI_SDO_ABORT_READ_ONLY), "attempt to write a read only object");
  EXPECT_STREQ(kiwi_sdo_abort_text(0x12345678u), "");
}

TEST(SdoCodec, DecodersReject) {
  kiwi_sdo_msg_t m;
  m.kind = 0x55;
  kiwi_can_frame_t f = raw(0x601, {0x40, 0x00, 0x10, 0x00}, 4);  // DLC must be 8
  EXPECT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_ERR_DLC);
  f = raw(0x602, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_ERR_ID);
  f = raw(0x581, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0});  // a response is no request
  EXPECT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_ERR_ID);
  f = raw(0x601, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0});
  f.flags = KIWI_CAN_FLAG_RTR;
  EXPECT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_ERR_FRAME);
  f.flags = KIWI_CAN_FLAG_EXTENDED;
  EXPECT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_ERR_FRAME);
  for (uint8_t cs : {5, 6, 7}) {  // block transfers and the reserved specifier
    f = raw(0x601, {static_cast<uint8_t>(cs << 5), 0x00, 0x10, 0x00, 0, 0, 0, 0});
    EXPECT_EQ(kiwi_sdo_decode_request(&f, 1, &m), KIWI_CO_ERR_VALUE) << int(cs);
    f.id = 0x581;
    EXPECT_EQ(kiwi_sdo_decode_response(&f, 1, &m), KIWI_CO_ERR_VALUE) << int(cs);
  }
  EXPECT_EQ(m.kind, 0x55u);  // untouched on errors
  EXPECT_EQ(kiwi_sdo_decode_request(&f, 0, &m), KIWI_CO_ERR_VALUE);
  EXPECT_EQ(kiwi_sdo_decode_request(&f, 1, nullptr), KIWI_CO_ERR_NULL);
  EXPECT_EQ(kiwi_sdo_decode_request(nullptr, 1, &m), KIWI_CO_ERR_NULL);
}

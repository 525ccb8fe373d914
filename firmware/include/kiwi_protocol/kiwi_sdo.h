/* CANopen SDO (CiA 301 §7.2.4) frame codec for both ends: the amplifier's SDO server and
 * the node's SDO client encode and decode the same frames here, so they cannot drift.
 * Expedited and segmented transfers (no block transfer: its command specifiers decode as
 * KIWI_CO_ERR_VALUE and a server answers them with KIWI_SDO_ABORT_COMMAND).
 *
 * Header-only, C99 and C++: static inline, no heap, no globals. Like kiwi_canopen.h,
 * encoders return KIWI_CO_OK or a negative KIWI_CO_ERR_*, decoders check flags, id and DLC
 * (always 8 for an SDO) before touching data and write *out only on KIWI_CO_OK.
 *
 * Frames: request (client -> server) 0x600 + node, response (server -> client) 0x580 + node.
 * Byte 0 is the command specifier, bytes 1-2 the index (little-endian), byte 3 the
 * subindex; segments carry up to 7 data bytes in bytes 1-7 instead. */
#ifndef KIWI_PROTOCOL_KIWI_SDO_H
#define KIWI_PROTOCOL_KIWI_SDO_H

#include <stdint.h>

#include "kiwi_protocol/kiwi_canopen.h"

#ifdef __cplusplus
extern "C" {
#endif

enum {
  KIWI_SDO_COB_REQUEST = 0x600u,  /* + node id, client -> server */
  KIWI_SDO_COB_RESPONSE = 0x580u, /* + node id, server -> client */
  KIWI_SDO_DLC = 8,
  KIWI_SDO_EXPEDITED_MAX = 4,     /* data bytes of an expedited transfer */
  KIWI_SDO_SEGMENT_MAX = 7        /* data bytes of one segment */
};

/* Command specifiers, bits 7..5 of byte 0. Client (ccs) and server (scs) use different
 * numbers for the same service: a download's initiate response is scs 3, its segment
 * response scs 1; an upload's initiate response scs 2, its segments scs 0. */
enum {
  KIWI_SDO_CCS_DOWNLOAD_SEGMENT = 0,
  KIWI_SDO_CCS_DOWNLOAD_INITIATE = 1,
  KIWI_SDO_CCS_UPLOAD_INITIATE = 2,
  KIWI_SDO_CCS_UPLOAD_SEGMENT = 3,
  KIWI_SDO_CS_ABORT = 4, /* both directions */
  KIWI_SDO_CCS_BLOCK_UPLOAD = 5,
  KIWI_SDO_CCS_BLOCK_DOWNLOAD = 6,
  KIWI_SDO_SCS_UPLOAD_SEGMENT = 0,
  KIWI_SDO_SCS_DOWNLOAD_SEGMENT = 1,
  KIWI_SDO_SCS_UPLOAD_INITIATE = 2,
  KIWI_SDO_SCS_DOWNLOAD_INITIATE = 3
};

/* Abort codes (CiA 301 table 22) the kiwi server sends; a client may receive any. */
enum {
  KIWI_SDO_ABORT_TOGGLE = 0x05030000u,         /* toggle bit not alternated */
  KIWI_SDO_ABORT_TIMEOUT = 0x05040000u,        /* SDO protocol timed out */
  KIWI_SDO_ABORT_COMMAND = 0x05040001u,        /* command specifier not valid or unknown */
  KIWI_SDO_ABORT_UNSUPPORTED = 0x06010000u,    /* unsupported access to an object */
  KIWI_SDO_ABORT_WRITE_ONLY = 0x06010001u,     /* attempt to read a write only object */
  KIWI_SDO_ABORT_READ_ONLY = 0x06010002u,      /* attempt to write a read only object */
  KIWI_SDO_ABORT_NO_OBJECT = 0x06020000u,      /* object does not exist in the dictionary */
  KIWI_SDO_ABORT_NOT_MAPPABLE = 0x06040041u,   /* object cannot be mapped to the PDO */
  KIWI_SDO_ABORT_MAP_LENGTH = 0x06040042u,     /* mapped objects would exceed the PDO length */
  KIWI_SDO_ABORT_PARAM_INCOMPATIBLE = 0x06040043u,
  KIWI_SDO_ABORT_HARDWARE = 0x06060000u,       /* access failed due to a hardware error */
  KIWI_SDO_ABORT_LENGTH = 0x06070010u,         /* data type does not match, length does not match */
  KIWI_SDO_ABORT_LENGTH_HIGH = 0x06070012u,
  KIWI_SDO_ABORT_LENGTH_LOW = 0x06070013u,
  KIWI_SDO_ABORT_NO_SUBINDEX = 0x06090011u,    /* subindex does not exist */
  KIWI_SDO_ABORT_VALUE_RANGE = 0x06090030u,    /* invalid value for parameter (download only) */
  KIWI_SDO_ABORT_VALUE_HIGH = 0x06090031u,
  KIWI_SDO_ABORT_VALUE_LOW = 0x06090032u,
  KIWI_SDO_ABORT_GENERAL = 0x08000000u,
  KIWI_SDO_ABORT_STORE = 0x08000020u,          /* data cannot be transferred or stored */
  KIWI_SDO_ABORT_STATE = 0x08000022u,          /* ... because of the present device state */
  KIWI_SDO_ABORT_NO_DATA = 0x08000024u         /* no data available */
};

/* What a decoded frame is. Requests come from a client, responses from a server. */
typedef enum kiwi_sdo_kind {
  KIWI_SDO_REQ_DOWNLOAD_INITIATE = 1, /* expedited (data, len) or segmented (size) */
  KIWI_SDO_REQ_DOWNLOAD_SEGMENT,      /* toggle, data, len, last */
  KIWI_SDO_REQ_UPLOAD_INITIATE,       /* index, subindex */
  KIWI_SDO_REQ_UPLOAD_SEGMENT,        /* toggle */
  KIWI_SDO_RESP_DOWNLOAD_INITIATE,    /* index, subindex */
  KIWI_SDO_RESP_DOWNLOAD_SEGMENT,     /* toggle */
  KIWI_SDO_RESP_UPLOAD_INITIATE,      /* expedited (data, len) or segmented (size) */
  KIWI_SDO_RESP_UPLOAD_SEGMENT,       /* toggle, data, len, last */
  KIWI_SDO_ABORT                      /* index, subindex, abort_code (either direction) */
} kiwi_sdo_kind_t;

typedef struct kiwi_sdo_msg {
  uint8_t kind;           /* kiwi_sdo_kind_t */
  uint16_t index;         /* initiate and abort frames */
  uint8_t subindex;
  uint8_t expedited;      /* initiate: 1 = data in this frame */
  uint8_t size_indicated; /* initiate: 1 = len (expedited) or size (segmented) is given */
  uint32_t size;          /* segmented initiate with size_indicated: total bytes */
  uint8_t toggle;         /* segments and their responses: 0 or 1 */
  uint8_t last;           /* segments: 1 = no more segments */
  uint8_t len;            /* data bytes: expedited 1..4 (4 when not indicated), segment 0..7 */
  uint8_t data[7];
  uint32_t abort_code;    /* KIWI_SDO_ABORT_* */
} kiwi_sdo_msg_t;

static inline void kiwi_sdo_msg_clear(kiwi_sdo_msg_t *m) {
  uint8_t i;
  m->kind = 0;
  m->index = 0;
  m->subindex = 0;
  m->expedited = 0;
  m->size_indicated = 0;
  m->size = 0;
  m->toggle = 0;
  m->last = 0;
  m->len = 0;
  for (i = 0; i < 7; ++i) m->data[i] = 0;
  m->abort_code = 0;
}

static inline void kiwi_sdo_put_multiplexer(kiwi_can_frame_t *f, uint16_t index, uint8_t subindex) {
  kiwi_co_put_u16(&f->data[1], index);
  f->data[3] = subindex;
}

/* ---- Shared frame builders (cob = KIWI_SDO_COB_REQUEST or _RESPONSE) ------ */

/* Initiate with data in the frame: expedited download request (ccs 1) or expedited upload
 * response (scs 2), 1..4 bytes, size indicated. */
static inline int kiwi_sdo_encode_expedited_(kiwi_can_frame_t *f, uint32_t cob, uint8_t cs, uint8_t node_id,
                                             uint16_t index, uint8_t subindex, const uint8_t *data,
                                             uint8_t len) {
  uint8_t i;
  if (f == 0 || data == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id) || len < 1 || len > KIWI_SDO_EXPEDITED_MAX) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, cob + node_id, KIWI_SDO_DLC);
  /* n (bits 3..2) = bytes of 4..7 without data, e = 1, s = 1 */
  f->data[0] = (uint8_t)((cs << 5) | ((KIWI_SDO_EXPEDITED_MAX - len) << 2) | 0x03u);
  kiwi_sdo_put_multiplexer(f, index, subindex);
  for (i = 0; i < len; ++i) f->data[4 + i] = data[i];
  return KIWI_CO_OK;
}

/* Initiate of a segmented transfer with its size: download request / upload response. */
static inline int kiwi_sdo_encode_segmented_initiate_(kiwi_can_frame_t *f, uint32_t cob, uint8_t cs,
                                                      uint8_t node_id, uint16_t index, uint8_t subindex,
                                                      uint32_t size) {
  if (f == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, cob + node_id, KIWI_SDO_DLC);
  f->data[0] = (uint8_t)((cs << 5) | 0x01u); /* e = 0, s = 1 */
  kiwi_sdo_put_multiplexer(f, index, subindex);
  kiwi_co_put_u32(&f->data[4], size);
  return KIWI_CO_OK;
}

/* A segment with 0..7 data bytes: download request (ccs 0) / upload response (scs 0). */
static inline int kiwi_sdo_encode_segment_(kiwi_can_frame_t *f, uint32_t cob, uint8_t node_id, uint8_t toggle,
                                           const uint8_t *data, uint8_t len, uint8_t last) {
  uint8_t i;
  if (f == 0 || (data == 0 && len > 0)) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id) || len > KIWI_SDO_SEGMENT_MAX || toggle > 1 || last > 1)
    return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, cob + node_id, KIWI_SDO_DLC);
  /* 000 t nnn c: n = bytes of 1..7 without data */
  f->data[0] = (uint8_t)((toggle << 4) | ((KIWI_SDO_SEGMENT_MAX - len) << 1) | last);
  for (i = 0; i < len; ++i) f->data[1 + i] = data[i];
  return KIWI_CO_OK;
}

/* Initiate frame with only the multiplexer: upload request (ccs 2), download response (scs 3). */
static inline int kiwi_sdo_encode_multiplexer_only_(kiwi_can_frame_t *f, uint32_t cob, uint8_t cs,
                                                    uint8_t node_id, uint16_t index, uint8_t subindex) {
  if (f == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, cob + node_id, KIWI_SDO_DLC);
  f->data[0] = (uint8_t)(cs << 5);
  kiwi_sdo_put_multiplexer(f, index, subindex);
  return KIWI_CO_OK;
}

/* Segment acknowledgement / request with only a toggle bit: download segment response
 * (scs 1), upload segment request (ccs 3). */
static inline int kiwi_sdo_encode_toggle_only_(kiwi_can_frame_t *f, uint32_t cob, uint8_t cs, uint8_t node_id,
                                               uint8_t toggle) {
  if (f == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id) || toggle > 1) return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, cob + node_id, KIWI_SDO_DLC);
  f->data[0] = (uint8_t)((cs << 5) | (toggle << 4));
  return KIWI_CO_OK;
}

/* ---- Client side: requests (0x600 + node) ---------------------------------- */
static inline int kiwi_sdo_encode_download_expedited(kiwi_can_frame_t *f, uint8_t node_id, uint16_t index,
                                                     uint8_t subindex, const uint8_t *data, uint8_t len) {
  return kiwi_sdo_encode_expedited_(f, KIWI_SDO_COB_REQUEST, KIWI_SDO_CCS_DOWNLOAD_INITIATE, node_id, index,
                                    subindex, data, len);
}

static inline int kiwi_sdo_encode_download_initiate(kiwi_can_frame_t *f, uint8_t node_id, uint16_t index,
                                                    uint8_t subindex, uint32_t size) {
  return kiwi_sdo_encode_segmented_initiate_(f, KIWI_SDO_COB_REQUEST, KIWI_SDO_CCS_DOWNLOAD_INITIATE, node_id,
                                             index, subindex, size);
}

static inline int kiwi_sdo_encode_download_segment(kiwi_can_frame_t *f, uint8_t node_id, uint8_t toggle,
                                                   const uint8_t *data, uint8_t len, uint8_t last) {
  return kiwi_sdo_encode_segment_(f, KIWI_SDO_COB_REQUEST, node_id, toggle, data, len, last);
}

static inline int kiwi_sdo_encode_upload_initiate(kiwi_can_frame_t *f, uint8_t node_id, uint16_t index,
                                                  uint8_t subindex) {
  return kiwi_sdo_encode_multiplexer_only_(f, KIWI_SDO_COB_REQUEST, KIWI_SDO_CCS_UPLOAD_INITIATE, node_id,
                                           index, subindex);
}

static inline int kiwi_sdo_encode_upload_segment_request(kiwi_can_frame_t *f, uint8_t node_id, uint8_t toggle) {
  return kiwi_sdo_encode_toggle_only_(f, KIWI_SDO_COB_REQUEST, KIWI_SDO_CCS_UPLOAD_SEGMENT, node_id, toggle);
}

/* ---- Server side: responses (0x580 + node) --------------------------------- */
static inline int kiwi_sdo_encode_download_response(kiwi_can_frame_t *f, uint8_t node_id, uint16_t index,
                                                    uint8_t subindex) {
  return kiwi_sdo_encode_multiplexer_only_(f, KIWI_SDO_COB_RESPONSE, KIWI_SDO_SCS_DOWNLOAD_INITIATE, node_id,
                                           index, subindex);
}

static inline int kiwi_sdo_encode_download_segment_response(kiwi_can_frame_t *f, uint8_t node_id,
                                                            uint8_t toggle) {
  return kiwi_sdo_encode_toggle_only_(f, KIWI_SDO_COB_RESPONSE, KIWI_SDO_SCS_DOWNLOAD_SEGMENT, node_id, toggle);
}

static inline int kiwi_sdo_encode_upload_expedited(kiwi_can_frame_t *f, uint8_t node_id, uint16_t index,
                                                   uint8_t subindex, const uint8_t *data, uint8_t len) {
  return kiwi_sdo_encode_expedited_(f, KIWI_SDO_COB_RESPONSE, KIWI_SDO_SCS_UPLOAD_INITIATE, node_id, index,
                                    subindex, data, len);
}

static inline int kiwi_sdo_encode_upload_initiate_response(kiwi_can_frame_t *f, uint8_t node_id, uint16_t index,
                                                           uint8_t subindex, uint32_t size) {
  return kiwi_sdo_encode_segmented_initiate_(f, KIWI_SDO_COB_RESPONSE, KIWI_SDO_SCS_UPLOAD_INITIATE, node_id,
                                             index, subindex, size);
}

static inline int kiwi_sdo_encode_upload_segment(kiwi_can_frame_t *f, uint8_t node_id, uint8_t toggle,
                                                 const uint8_t *data, uint8_t len, uint8_t last) {
  return kiwi_sdo_encode_segment_(f, KIWI_SDO_COB_RESPONSE, node_id, toggle, data, len, last);
}

/* ---- Abort (either side: cob = KIWI_SDO_COB_REQUEST from a client,
 *      KIWI_SDO_COB_RESPONSE from a server) ------------------------------------ */
static inline int kiwi_sdo_encode_abort(kiwi_can_frame_t *f, uint32_t cob, uint8_t node_id, uint16_t index,
                                        uint8_t subindex, uint32_t abort_code) {
  if (f == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id) || (cob != KIWI_SDO_COB_REQUEST && cob != KIWI_SDO_COB_RESPONSE))
    return KIWI_CO_ERR_VALUE;
  kiwi_co_frame_init(f, cob + node_id, KIWI_SDO_DLC);
  f->data[0] = (uint8_t)(KIWI_SDO_CS_ABORT << 5);
  kiwi_sdo_put_multiplexer(f, index, subindex);
  kiwi_co_put_u32(&f->data[4], abort_code);
  return KIWI_CO_OK;
}

/* ---- Decoders -------------------------------------------------------------- */

static inline void kiwi_sdo_decode_initiate_(const kiwi_can_frame_t *f, kiwi_sdo_msg_t *m) {
  const uint8_t b0 = f->data[0];
  uint8_t i;
  m->index = kiwi_co_get_u16(&f->data[1]);
  m->subindex = f->data[3];
  m->expedited = (uint8_t)((b0 >> 1) & 1u);
  m->size_indicated = (uint8_t)(b0 & 1u);
  if (m->expedited) {
    /* without size indication the client sent "up to 4 bytes": take all 4 */
    m->len = (uint8_t)(m->size_indicated ? (uint8_t)(4u - ((b0 >> 2) & 3u)) : 4u);
    for (i = 0; i < m->len; ++i) m->data[i] = f->data[4 + i];
    m->size = m->len;
  } else if (m->size_indicated) {
    m->size = kiwi_co_get_u32(&f->data[4]);
  }
}

static inline void kiwi_sdo_decode_segment_(const kiwi_can_frame_t *f, kiwi_sdo_msg_t *m) {
  const uint8_t b0 = f->data[0];
  uint8_t i;
  m->toggle = (uint8_t)((b0 >> 4) & 1u);
  m->last = (uint8_t)(b0 & 1u);
  m->len = (uint8_t)(KIWI_SDO_SEGMENT_MAX - ((b0 >> 1) & 7u));
  for (i = 0; i < m->len; ++i) m->data[i] = f->data[1 + i];
}

static inline void kiwi_sdo_decode_abort_(const kiwi_can_frame_t *f, kiwi_sdo_msg_t *m) {
  m->kind = KIWI_SDO_ABORT;
  m->index = kiwi_co_get_u16(&f->data[1]);
  m->subindex = f->data[3];
  m->abort_code = kiwi_co_get_u32(&f->data[4]);
}

/* A request to node_id's server (0x600 + node). KIWI_CO_ERR_VALUE: a command specifier
 * this codec does not implement (block transfer, 7); a server answers it with
 * KIWI_SDO_ABORT_COMMAND (the multiplexer is in bytes 1..3 for block initiates). */
static inline int kiwi_sdo_decode_request(const kiwi_can_frame_t *f, uint8_t node_id, kiwi_sdo_msg_t *out) {
  kiwi_sdo_msg_t m;
  int rc;
  if (out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_SDO_COB_REQUEST + node_id, KIWI_SDO_DLC);
  if (rc != KIWI_CO_OK) return rc;
  kiwi_sdo_msg_clear(&m);
  switch (f->data[0] >> 5) {
    case KIWI_SDO_CCS_DOWNLOAD_INITIATE:
      m.kind = KIWI_SDO_REQ_DOWNLOAD_INITIATE;
      kiwi_sdo_decode_initiate_(f, &m);
      break;
    case KIWI_SDO_CCS_DOWNLOAD_SEGMENT:
      m.kind = KIWI_SDO_REQ_DOWNLOAD_SEGMENT;
      kiwi_sdo_decode_segment_(f, &m);
      break;
    case KIWI_SDO_CCS_UPLOAD_INITIATE:
      m.kind = KIWI_SDO_REQ_UPLOAD_INITIATE;
      m.index = kiwi_co_get_u16(&f->data[1]);
      m.subindex = f->data[3];
      break;
    case KIWI_SDO_CCS_UPLOAD_SEGMENT:
      m.kind = KIWI_SDO_REQ_UPLOAD_SEGMENT;
      m.toggle = (uint8_t)((f->data[0] >> 4) & 1u);
      break;
    case KIWI_SDO_CS_ABORT:
      kiwi_sdo_decode_abort_(f, &m);
      break;
    default:
      return KIWI_CO_ERR_VALUE;
  }
  *out = m;
  return KIWI_CO_OK;
}

/* A response from node_id's server (0x580 + node). KIWI_CO_ERR_VALUE: block-transfer or
 * reserved command specifier (5..7). */
static inline int kiwi_sdo_decode_response(const kiwi_can_frame_t *f, uint8_t node_id, kiwi_sdo_msg_t *out) {
  kiwi_sdo_msg_t m;
  int rc;
  if (out == 0) return KIWI_CO_ERR_NULL;
  if (!kiwi_co_node_id_valid(node_id)) return KIWI_CO_ERR_VALUE;
  rc = kiwi_co_check_rx(f, KIWI_SDO_COB_RESPONSE + node_id, KIWI_SDO_DLC);
  if (rc != KIWI_CO_OK) return rc;
  kiwi_sdo_msg_clear(&m);
  switch (f->data[0] >> 5) {
    case KIWI_SDO_SCS_DOWNLOAD_INITIATE:
      m.kind = KIWI_SDO_RESP_DOWNLOAD_INITIATE;
      m.index = kiwi_co_get_u16(&f->data[1]);
      m.subindex = f->data[3];
      break;
    case KIWI_SDO_SCS_DOWNLOAD_SEGMENT:
      m.kind = KIWI_SDO_RESP_DOWNLOAD_SEGMENT;
      m.toggle = (uint8_t)((f->data[0] >> 4) & 1u);
      break;
    case KIWI_SDO_SCS_UPLOAD_INITIATE:
      m.kind = KIWI_SDO_RESP_UPLOAD_INITIATE;
      kiwi_sdo_decode_initiate_(f, &m);
      break;
    case KIWI_SDO_SCS_UPLOAD_SEGMENT:
      m.kind = KIWI_SDO_RESP_UPLOAD_SEGMENT;
      kiwi_sdo_decode_segment_(f, &m);
      break;
    case KIWI_SDO_CS_ABORT:
      kiwi_sdo_decode_abort_(f, &m);
      break;
    default:
      return KIWI_CO_ERR_VALUE;
  }
  *out = m;
  return KIWI_CO_OK;
}

/* The little-endian value of an expedited transfer's 1..4 data bytes (unsigned). */
static inline uint32_t kiwi_sdo_expedited_value(const kiwi_sdo_msg_t *m) {
  uint32_t v = 0;
  uint8_t i;
  for (i = 0; i < m->len && i < KIWI_SDO_EXPEDITED_MAX; ++i) v |= (uint32_t)m->data[i] << (8u * i);
  return v;
}

/* Short English text of an abort code, for logs and error messages ("" when unknown). */
static inline const char *kiwi_sdo_abort_text(uint32_t code) {
  switch (code) {
    case KIWI_SDO_ABORT_TOGGLE: return "toggle bit not alternated";
    case KIWI_SDO_ABORT_TIMEOUT: return "SDO protocol timed out";
    case KIWI_SDO_ABORT_COMMAND: return "command specifier not valid or unknown";
    case KIWI_SDO_ABORT_UNSUPPORTED: return "unsupported access to an object";
    case KIWI_SDO_ABORT_WRITE_ONLY: return "attempt to read a write only object";
    case KIWI_SDO_ABORT_READ_ONLY: return "attempt to write a read only object";
    case KIWI_SDO_ABORT_NO_OBJECT: return "object does not exist in the object dictionary";
    case KIWI_SDO_ABORT_NOT_MAPPABLE: return "object cannot be mapped to the PDO";
    case KIWI_SDO_ABORT_MAP_LENGTH: return "number and length of mapped objects exceed the PDO length";
    case KIWI_SDO_ABORT_PARAM_INCOMPATIBLE: return "general parameter incompatibility";
    case KIWI_SDO_ABORT_HARDWARE: return "access failed due to a hardware error";
    case KIWI_SDO_ABORT_LENGTH: return "data type does not match, length of service parameter does not match";
    case KIWI_SDO_ABORT_LENGTH_HIGH: return "data type does not match, length of service parameter too high";
    case KIWI_SDO_ABORT_LENGTH_LOW: return "data type does not match, length of service parameter too low";
    case KIWI_SDO_ABORT_NO_SUBINDEX: return "sub-index does not exist";
    case KIWI_SDO_ABORT_VALUE_RANGE: return "invalid value for parameter";
    case KIWI_SDO_ABORT_VALUE_HIGH: return "value of parameter written too high";
    case KIWI_SDO_ABORT_VALUE_LOW: return "value of parameter written too low";
    case KIWI_SDO_ABORT_GENERAL: return "general error";
    case KIWI_SDO_ABORT_STORE: return "data cannot be transferred or stored to the application";
    case KIWI_SDO_ABORT_STATE: return "data cannot be transferred or stored because of the present device state";
    case KIWI_SDO_ABORT_NO_DATA: return "no data available";
    default: return "";
  }
}

#ifdef __cplusplus
}
#endif

#endif /* KIWI_PROTOCOL_KIWI_SDO_H */

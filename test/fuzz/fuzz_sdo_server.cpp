// libFuzzer target: the amplifier's SDO server and its table-driven PDOs. One amplifier with
// a fake HAL (steady 24 V, so the drive can be enabled); the input is a program of SDO
// requests (raw 8-byte frames, or well-formed requests to a real table row so transfers get
// deep: expedited and segmented, up and down, PDO remapping), NMT commands, RPDOs of the
// present mapping, SYNCs, control ticks and time steps (SDO timeout).
// Invariants: every SDO answer is one 8-byte frame on 0x580 + n; an SDO that was aborted
// leaves the whole amplifier (everything but the SDO server's own transfer state) exactly
// as it was, in particular its CiA 402 drive state; a successful one changes the drive state
// only when it wrote the controlword 0x6040; TPDO and SDO frames never exceed 8 bytes.
#include "kiwi_protocol/kiwi_sdo.h"
#include "kiwi_servo/kiwi_od.h"
#include "kiwi_servo/kiwi_servo.h"

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace {

struct FakeHardware {
  uint32_t now_us = 0;
  unsigned sdo_responses = 0;
  bool last_was_abort = false;
};

void setDuty(void*, float a, float b) {
  if (!(a >= 0.0f && a <= 1.0f && b >= 0.0f && b <= 1.0f)) __builtin_trap();
}
void setBridge(void*, bool) {}
float readCurrent(void*) { return 0.0f; }
float readBus(void*) { return 24.0f; }
bool readEncoder(void*, uint32_t* counts) {
  *counts = 0;
  return true;
}
bool transmit(void* u, const kiwi_can_frame_t* f) {
  auto* hw = static_cast<FakeHardware*>(u);
  if (f->dlc > 8) __builtin_trap();
  if (f->id == KIWI_SDO_COB_RESPONSE + 1) {
    if (f->dlc != 8) __builtin_trap();
    ++hw->sdo_responses;
    hw->last_was_abort = f->data[0] == 0x80;
  }
  return true;
}
void setFaultLine(void*, bool) {}
uint32_t now(void* u) { return static_cast<FakeHardware*>(u)->now_us; }

// Everything of the amplifier except the SDO server's transfer state, kept between calls
// (static: no 1 kB copies poisoned and unpoisoned on the stack per request).
constexpr std::size_t kSdoBegin = offsetof(kiwi_servo_t, sdo);
constexpr std::size_t kSdoEnd = kSdoBegin + sizeof(kiwi_servo_sdo_t);
struct Snapshot {
  uint8_t bytes[sizeof(kiwi_servo_t)];
  void take(const kiwi_servo_t& s) { std::memcpy(bytes, &s, sizeof bytes); }
  bool same(const kiwi_servo_t& s) const {
    const auto* p = reinterpret_cast<const uint8_t*>(&s);
    return std::memcmp(bytes, p, kSdoBegin) == 0 &&
           std::memcmp(bytes + kSdoEnd, p + kSdoEnd, sizeof bytes - kSdoEnd) == 0;
  }
};

// Deliver one SDO request and check the invariants.
void sdoRequest(kiwi_servo_t& servo, FakeHardware& hw, const kiwi_can_frame_t& f) {
  static Snapshot snapshot;
  snapshot.take(servo);
  const kiwi_co402_state_t state = kiwi_servo_drive_state(&servo);
  const uint8_t cs = f.data[0] >> 5;
  const uint16_t index = (cs == KIWI_SDO_CCS_DOWNLOAD_INITIATE || cs == KIWI_SDO_CCS_UPLOAD_INITIATE)
                             ? kiwi_co_get_u16(&f.data[1])
                             : servo.sdo.index;
  const bool serving = kiwi_servo_nmt_state(&servo) == KIWI_CO_NMT_STATE_PRE_OPERATIONAL ||
                       kiwi_servo_nmt_state(&servo) == KIWI_CO_NMT_STATE_OPERATIONAL;
  hw.sdo_responses = 0;
  hw.last_was_abort = false;
  kiwi_servo_on_can_frame(&servo, &f);
  if (hw.sdo_responses > 1) __builtin_trap();
  if (!serving && hw.sdo_responses != 0) __builtin_trap();
  if (hw.sdo_responses == 1 && hw.last_was_abort) {
    if (!snapshot.same(servo)) __builtin_trap();
    if (kiwi_servo_drive_state(&servo) != state) __builtin_trap();
  }
  if (kiwi_servo_drive_state(&servo) != state && (index != 0x6040 || hw.last_was_abort)) __builtin_trap();
}

// A freshly initialised amplifier, made once: each input starts from a copy of it (the
// same state kiwi_servo_init leaves, without its cost in every execution).
const kiwi_servo_t& freshAmplifier() {
  static FakeHardware boot_hw;
  static kiwi_servo_t fresh = [] {
    kiwi_servo_hal_t hal{&boot_hw, setDuty, setBridge, readCurrent, readBus, readEncoder, transmit, setFaultLine, now};
    kiwi_servo_config_t config;
    kiwi_servo_default_config(&config, 1);
    kiwi_servo_t servo;
    if (kiwi_servo_init(&servo, &config, &hal) != KIWI_SERVO_OK) __builtin_trap();
    return servo;
  }();
  return fresh;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  FakeHardware hw;
  kiwi_servo_t servo = freshAmplifier();
  servo.hal.user = &hw;
  uint16_t rows = 0;
  const kiwi_od_entry_t* table = kiwi_od_table(&rows);

  // At most this many operations per input: longer programs add little and would cost the
  // executions per second that CI's 20 s need (>= 1e6 inputs).
  for (int ops = 0; ops < 16 && size >= 1; ++ops) {
    const uint8_t op = data[0] & 7;
    ++data;
    --size;
    kiwi_can_frame_t f;
    if (op <= 1 && size >= 8) {  // a raw SDO request
      kiwi_co_frame_init(&f, KIWI_SDO_COB_REQUEST + 1, 8);
      std::memcpy(f.data, data, 8);
      data += 8;
      size -= 8;
      sdoRequest(servo, hw, f);
    } else if (op == 2 && size >= 7) {  // a well-formed request to a real object
      const kiwi_od_entry_t& e = table[(data[0] | (data[1] << 8)) % rows];
      const uint8_t kind = data[2] % 6;
      uint8_t value[8] = {0};  // a segment takes up to 7 bytes
      std::memcpy(value, data + 3, 4);
      data += 7;
      size -= 7;
      const uint8_t len = static_cast<uint8_t>(1 + (value[0] & 3));
      if (kind == 0) {
        kiwi_sdo_encode_upload_initiate(&f, 1, e.index, e.subindex);
      } else if (kind == 1) {  // mostly the right size
        const uint8_t right = kiwi_od_type_size(e.data_type);
        kiwi_sdo_encode_download_expedited(&f, 1, e.index, e.subindex, value,
                                           (value[1] & 7) != 0 && right > 0 ? right : len);
      } else if (kind == 2) {
        kiwi_sdo_encode_download_initiate(&f, 1, e.index, e.subindex, value[1] & 7);
      } else if (kind == 3) {
        kiwi_sdo_encode_download_segment(&f, 1, value[1] & 1, value, static_cast<uint8_t>(value[2] % 8),
                                         value[3] & 1);
      } else if (kind == 4) {
        kiwi_sdo_encode_upload_segment_request(&f, 1, value[1] & 1);
      } else {
        kiwi_sdo_encode_abort(&f, KIWI_SDO_COB_REQUEST, 1, e.index, e.subindex, KIWI_SDO_ABORT_GENERAL);
      }
      sdoRequest(servo, hw, f);
    } else if (op == 3 && size >= 1) {  // NMT; reset communication (the costly one) 1 in 8
      static constexpr uint8_t kCommands[8] = {KIWI_CO_NMT_START, KIWI_CO_NMT_ENTER_PRE_OPERATIONAL,
                                               KIWI_CO_NMT_STOP, KIWI_CO_NMT_START,
                                               KIWI_CO_NMT_ENTER_PRE_OPERATIONAL, KIWI_CO_NMT_START,
                                               KIWI_CO_NMT_ENTER_PRE_OPERATIONAL, KIWI_CO_NMT_RESET_COMMUNICATION};
      kiwi_co_nmt_encode(&f, kCommands[data[0] & 7], 1);
      ++data;
      --size;
      kiwi_servo_on_can_frame(&servo, &f);
    } else if (op == 4 && size >= 9) {  // an RPDO on a present mapping (its COB-ID and DLC)
      const kiwi_servo_pdo_t& pdo = servo.pdo[data[0] % KIWI_OD_RPDO_COUNT];
      kiwi_co_frame_init(&f, pdo.cob_id & 0x7FF, pdo.bytes);
      std::memcpy(f.data, data + 1, 8);
      data += 9;
      size -= 9;
      kiwi_servo_on_can_frame(&servo, &f);
    } else if (op == 5) {  // SYNC on the configured identifier
      kiwi_co_frame_init(&f, servo.cob_id_sync & 0x7FF, 0);
      kiwi_servo_on_can_frame(&servo, &f);
    } else if (op == 6) {  // one control tick (SDO timeout, heartbeat)
      kiwi_servo_control_tick(&servo);
      hw.now_us += 1000;
    } else if (op == 7 && size >= 1) {  // a time jump (SDO timeout is 1 s)
      hw.now_us += static_cast<uint32_t>(data[0]) * 10000u;
      ++data;
      --size;
    } else {
      break;
    }
  }
  return 0;
}

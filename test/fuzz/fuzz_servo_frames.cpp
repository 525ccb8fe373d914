// libFuzzer target: the amplifier firmware's frame handling. One amplifier with a fake HAL
// whose measurements come from the input; the input is a program of frames, PWM ticks,
// control ticks and time steps, with well-formed RPDO1/RPDO3 frames among the raw ones so the
// drive reaches Operation enabled and takes force budgets. The first byte chooses the rated
// torque (0 = no torque interface). Invariants: duties stay in [0, 1]; while a fault is
// latched after a control tick, the fault line is asserted and the motor gets voltage only in
// Fault reaction active (the quick-stop ramp) and only for faults in the quick-stop mask; the
// current demand never exceeds current_limit_A in magnitude, and while a budget is held
// (Operation enabled only) it stays within the budget's [-negative, +positive].
#include "kiwi_servo/kiwi_servo.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace {

struct FakeHardware {
  float duty_a = 0.5f, duty_b = 0.5f;
  bool bridge_enabled = false;
  bool fault_line = false;
  float current_A = 0.0f;
  float bus_voltage_V = 24.0f;
  uint32_t encoder = 0;
  bool encoder_ok = true;
  uint32_t now_us = 0;
  unsigned frames_sent = 0;
};

void setDuty(void* u, float a, float b) {
  auto* hw = static_cast<FakeHardware*>(u);
  if (!(a >= 0.0f && a <= 1.0f && b >= 0.0f && b <= 1.0f)) __builtin_trap();
  hw->duty_a = a;
  hw->duty_b = b;
}
void setBridge(void* u, bool on) { static_cast<FakeHardware*>(u)->bridge_enabled = on; }
float readCurrent(void* u) { return static_cast<FakeHardware*>(u)->current_A; }
float readBus(void* u) { return static_cast<FakeHardware*>(u)->bus_voltage_V; }
bool readEncoder(void* u, uint32_t* counts) {
  auto* hw = static_cast<FakeHardware*>(u);
  *counts = hw->encoder;
  return hw->encoder_ok;
}
bool transmit(void* u, const kiwi_can_frame_t* f) {
  if (f->dlc > 8) __builtin_trap();
  ++static_cast<FakeHardware*>(u)->frames_sent;
  return true;
}
void setFaultLine(void* u, bool on) { static_cast<FakeHardware*>(u)->fault_line = on; }
uint32_t now(void* u) { return static_cast<FakeHardware*>(u)->now_us; }

float boundedFloat(const uint8_t* p, float lo, float hi) {
  uint16_t raw;
  std::memcpy(&raw, p, 2);
  return lo + (hi - lo) * static_cast<float>(raw) / 65535.0f;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  FakeHardware hw;
  kiwi_servo_hal_t hal{&hw, setDuty, setBridge, readCurrent, readBus, readEncoder, transmit, setFaultLine, now};
  kiwi_servo_config_t config;
  kiwi_servo_default_config(&config, 1);
  if (size >= 1) {
    config.rated_torque_mNm = (data[0] & 1) ? 0u : 150u + data[0];
    ++data;
    --size;
  }
  kiwi_servo_t servo;
  if (kiwi_servo_init(&servo, &config, &hal) != KIWI_SERVO_OK) __builtin_trap();

  while (size >= 1) {
    const uint8_t op = data[0] % 7;
    ++data;
    --size;
    if (op == 0 && size >= 14) {  // a frame: id (4), flags, dlc, data (8)
      kiwi_can_frame_t f;
      std::memcpy(&f.id, data, 4);
      f.id &= 0x7FF | (data[4] & 1 ? 0x1FFFF800u : 0u);
      f.flags = data[4];
      f.dlc = data[5];
      std::memcpy(f.data, data + 6, 8);
      data += 14;
      size -= 14;
      kiwi_servo_on_can_frame(&servo, &f);
    } else if (op == 1) {
      kiwi_servo_pwm_tick(&servo);
      hw.now_us += 50;
    } else if (op == 2) {
      kiwi_servo_control_tick(&servo);
      hw.now_us += 1000;
      const uint16_t faults = kiwi_servo_fault_bits(&servo);
      if (faults != 0) {
        if (!hw.fault_line) __builtin_trap();
        // Voltage on the motor only while the fault reaction ramps it to standstill, and
        // never with a fault that must open the bridge at once (over-current, or any fault
        // outside the quick-stop mask).
        const bool driving = hw.bridge_enabled && hw.duty_a != hw.duty_b;
        if (driving && kiwi_servo_drive_state(&servo) != KIWI_CO402_FAULT_REACTION_ACTIVE) __builtin_trap();
        if (driving && (faults & ~config.quick_stop_fault_mask) != 0) __builtin_trap();
      }
      // The budget never lifts the demand beyond the configured limit (also not NaN).
      const float demand = kiwi_servo_current_reference_A(&servo);
      if (!(std::fabs(demand) <= config.current_limit_A)) __builtin_trap();
      if (servo.torque_budget_held) {
        if (kiwi_servo_drive_state(&servo) != KIWI_CO402_OPERATION_ENABLED) __builtin_trap();
        if (config.rated_torque_mNm == 0u) __builtin_trap();
        if (demand > servo.positive_current_limit_A || demand < -servo.negative_current_limit_A) __builtin_trap();
      }
    } else if (op == 5 && size >= 6) {  // a well-formed RPDO3 for this node
      kiwi_co_rpdo3_t p;
      uint16_t raw;
      std::memcpy(&raw, data, 2);
      p.torque_offset_permille = static_cast<int16_t>(raw);
      std::memcpy(&p.positive_torque_limit_permille, data + 2, 2);
      std::memcpy(&p.negative_torque_limit_permille, data + 4, 2);
      data += 6;
      size -= 6;
      kiwi_can_frame_t f;
      if (kiwi_co_rpdo3_encode(&f, 1, &p) != KIWI_CO_OK) __builtin_trap();
      kiwi_servo_on_can_frame(&servo, &f);
    } else if (op == 6 && size >= 3) {  // a well-formed RPDO1, mostly a canonical command
      static constexpr uint16_t kCommands[7] = {KIWI_CW_CMD_SHUTDOWN, KIWI_CW_CMD_SWITCH_ON,
                                                KIWI_CW_CMD_ENABLE_OPERATION, KIWI_CW_CMD_QUICK_STOP,
                                                KIWI_CW_CMD_DISABLE_VOLTAGE, KIWI_CW_CMD_FAULT_RESET,
                                                KIWI_CW_CMD_DISABLE_OPERATION};
      kiwi_co_rpdo1_t p;
      std::memcpy(&p.controlword, data, 2);
      if ((data[0] & 7) != 7) p.controlword = kCommands[data[0] & 7];
      p.target_velocity_mrad_s = static_cast<int8_t>(data[2]) * 10000;
      p.mode_of_operation = (data[1] & 1) ? KIWI_CO_MODE_CSP : KIWI_CO_MODE_CSV;
      const bool start = (data[1] & 2) != 0;
      data += 3;
      size -= 3;
      kiwi_can_frame_t f;
      if (start && kiwi_servo_nmt_state(&servo) != KIWI_CO_NMT_STATE_OPERATIONAL) {
        if (kiwi_co_nmt_encode(&f, KIWI_CO_NMT_START, 1) != KIWI_CO_OK) __builtin_trap();
        kiwi_servo_on_can_frame(&servo, &f);  // the master starts the node before streaming
      }
      if (kiwi_co_rpdo1_encode(&f, 1, &p) != KIWI_CO_OK) __builtin_trap();
      kiwi_servo_on_can_frame(&servo, &f);
    } else if (op == 3 && size >= 6) {  // new measurements
      hw.current_A = boundedFloat(data, -60.0f, 60.0f);
      hw.bus_voltage_V = boundedFloat(data + 2, 0.0f, 60.0f);
      uint16_t step;
      std::memcpy(&step, data + 4, 2);
      hw.encoder += static_cast<int16_t>(step);
      hw.encoder_ok = (step & 0xFF) != 0xFF;
      data += 6;
      size -= 6;
    } else if (op == 4 && size >= 2) {  // time jumps, including wrap-around
      uint16_t jump;
      std::memcpy(&jump, data, 2);
      hw.now_us += static_cast<uint32_t>(jump) * 97u;
      data += 2;
      size -= 2;
    } else {
      break;
    }
  }
  return 0;
}

// libFuzzer target: the amplifier firmware's frame handling. One amplifier with a fake HAL
// whose measurements come from the input; the input is a program of frames, PWM ticks,
// control ticks and time steps. Invariants: duties stay in [0, 1]; while a fault is latched
// after a control tick, the fault line is asserted and the motor gets voltage only in Fault
// reaction active (the quick-stop ramp) and only for faults in the quick-stop mask.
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
  kiwi_servo_t servo;
  if (kiwi_servo_init(&servo, &config, &hal) != KIWI_SERVO_OK) __builtin_trap();

  while (size >= 1) {
    const uint8_t op = data[0] % 5;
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

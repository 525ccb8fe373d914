// One simulated amplifier for the firmware's host tests: a kiwi_servo_t wired
// to a DcMotorModel through a HAL whose user pointer is this object, plus a CAN
// transmit log and knobs to inject sensor faults. Firmware-only (standalone
// build); the package runs amplifiers on a bus with sim::AmplifierBank.
#ifndef KIWI_FIRMWARE_TEST_SIM_AMPLIFIER_H
#define KIWI_FIRMWARE_TEST_SIM_AMPLIFIER_H

#include <cstdint>
#include <vector>

#include "dc_motor_model.h"
#include "kiwi_protocol/kiwi_canopen.h"
#include "kiwi_servo/kiwi_servo.h"

namespace kiwi_test {

class SimAmplifier {
 public:
  explicit SimAmplifier(uint8_t node_id = 1, const DcMotorParams &motor = DcMotorParams())
      : motor(motor) {
    kiwi_servo_default_config(&config, node_id);
    hal.user = this;
    hal.set_pwm_duty = [](void *u, float a, float b) {
      auto *s = static_cast<SimAmplifier *>(u);
      s->duty_a = a;
      s->duty_b = b;
    };
    hal.set_bridge_enabled = [](void *u, bool e) { static_cast<SimAmplifier *>(u)->bridge_enabled = e; };
    hal.read_current_A = [](void *u) {
      auto *s = static_cast<SimAmplifier *>(u);
      return s->current_sensor_override ? s->current_override_A
                                        : static_cast<float>(s->motor.current_A);
    };
    hal.read_bus_voltage_V = [](void *u) { return static_cast<float>(static_cast<SimAmplifier *>(u)->bus_voltage_V); };
    hal.read_encoder = [](void *u, uint32_t *counts) {
      auto *s = static_cast<SimAmplifier *>(u);
      *counts = s->motor.encoder_counts() + s->encoder_offset;
      return s->encoder_ok;
    };
    hal.can_transmit = [](void *u, const kiwi_can_frame_t *f) {
      static_cast<SimAmplifier *>(u)->tx.push_back(*f);
      return true;
    };
    hal.set_fault_line = [](void *u, bool a) { static_cast<SimAmplifier *>(u)->fault_line = a; };
    hal.now_us = [](void *u) { return static_cast<SimAmplifier *>(u)->time_us; };
  }

  void set_time_base(uint32_t t) {
    time_base_us = t;
    time_us = t;
  }

  int init() { return kiwi_servo_init(&servo, &config, &hal); }

  uint32_t pwm_per_control() const { return config.pwm_rate_hz / config.control_rate_hz; }

  // One PWM period: sample + current loop, then the plant for one period.
  void pwm_period() {
    kiwi_servo_pwm_tick(&servo);
    const double dt = 1.0 / config.pwm_rate_hz;
    motor.step(duty_a, duty_b, bridge_enabled, bus_voltage_V, dt);
    time_us_exact += dt * 1e6;
    time_us = time_base_us + static_cast<uint32_t>(time_us_exact + 0.5);
    if (++pwm_count % pwm_per_control() == 0 && control_ticks_enabled)
      kiwi_servo_control_tick(&servo);
  }

  void run_s(double seconds) {
    const long n = static_cast<long>(seconds * config.pwm_rate_hz + 0.5);
    for (long k = 0; k < n; ++k) pwm_period();
  }

  void run_control_ticks(int n) {
    for (int k = 0; k < n; ++k) {
      for (uint32_t j = 0; j < pwm_per_control(); ++j) pwm_period();
    }
  }

  void receive(const kiwi_can_frame_t &f) { kiwi_servo_on_can_frame(&servo, &f); }

  void nmt(uint8_t command, uint8_t node = 0) {
    kiwi_can_frame_t f;
    kiwi_co_nmt_encode(&f, command, node);
    receive(f);
  }

  void sync() {
    kiwi_can_frame_t f;
    kiwi_co_sync_encode(&f, 0);
    receive(f);
  }

  void rpdo1(uint16_t controlword, int32_t velocity_mrad_s = 0, int8_t mode = KIWI_CO_MODE_CSV) {
    kiwi_co_rpdo1_t p{controlword, velocity_mrad_s, mode};
    kiwi_can_frame_t f;
    kiwi_co_rpdo1_encode(&f, config.node_id, &p);
    receive(f);
  }

  void rpdo2(int32_t position_inc, int32_t velocity_offset_mrad_s = 0) {
    kiwi_co_rpdo2_t p{position_inc, velocity_offset_mrad_s};
    kiwi_can_frame_t f;
    kiwi_co_rpdo2_encode(&f, config.node_id, &p);
    receive(f);
  }

  // Force budget: torque offset and limits in per mille of the rated torque.
  void rpdo3(int16_t offset_permille, uint16_t positive_permille, uint16_t negative_permille) {
    kiwi_co_rpdo3_t p{offset_permille, positive_permille, negative_permille};
    kiwi_can_frame_t f;
    kiwi_co_rpdo3_encode(&f, config.node_id, &p);
    receive(f);
  }

  // The master's cyclic RPDO1 stream: one frame per control tick.
  void stream(double seconds, uint16_t controlword, int32_t velocity_mrad_s = 0,
              int8_t mode = KIWI_CO_MODE_CSV) {
    const long ticks = static_cast<long>(seconds * config.control_rate_hz + 0.5);
    for (long k = 0; k < ticks; ++k) {
      rpdo1(controlword, velocity_mrad_s, mode);
      run_control_ticks(1);
    }
  }

  // NMT start and CiA 402 shutdown -> switch on -> enable operation.
  void enable(int8_t mode = KIWI_CO_MODE_CSV) {
    nmt(KIWI_CO_NMT_START, config.node_id);
    rpdo1(KIWI_CW_CMD_SHUTDOWN, 0, mode);
    rpdo1(KIWI_CW_CMD_SWITCH_ON, 0, mode);
    rpdo1(KIWI_CW_CMD_ENABLE_OPERATION, 0, mode);
  }

  // Statusword as the ROS node would see it: SYNC, then decode TPDO1.
  uint16_t statusword_via_can() {
    tx.clear();
    sync();
    kiwi_co_tpdo1_t t{};
    for (const auto &f : tx)
      if (kiwi_co_tpdo1_decode(&f, config.node_id, &t) == KIWI_CO_OK) return t.statusword;
    return 0xFFFF;
  }

  std::vector<kiwi_can_frame_t> frames_with_id(uint32_t id) const {
    std::vector<kiwi_can_frame_t> out;
    for (const auto &f : tx)
      if (f.id == id) out.push_back(f);
    return out;
  }

  DcMotorModel motor;
  kiwi_servo_config_t config{};
  kiwi_servo_hal_t hal{};
  kiwi_servo_t servo{};

  double bus_voltage_V = 24.0;
  float duty_a = -1, duty_b = -1;  // -1: never written
  bool bridge_enabled = false;
  bool fault_line = false;
  bool encoder_ok = true;
  uint32_t encoder_offset = 0;     // added to the counts: jump injection
  bool control_ticks_enabled = true;  // false: the current loop runs alone
  bool current_sensor_override = false;
  float current_override_A = 0;
  uint32_t time_base_us = 0;       // start of the time base (test wrap-around)
  uint32_t time_us = 0;
  double time_us_exact = 0;
  uint64_t pwm_count = 0;
  std::vector<kiwi_can_frame_t> tx;
};

}  // namespace kiwi_test

#endif  // KIWI_FIRMWARE_TEST_SIM_AMPLIFIER_H

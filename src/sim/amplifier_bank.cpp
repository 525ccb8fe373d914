#include "kiwi_controller/sim/amplifier_bank.hpp"

#include "kiwi_controller/loop/loop_timing.hpp"


#include <algorithm>
#include <chrono>
#include <cmath>

namespace kiwi_controller {
namespace sim {

bool tryReceive(can::Transport& bus, kiwi_can_frame_t& out) {
  // No poll() of pollFd() first: a transport may hold frames it has already read (the UDP
  // bus reads up to 16 datagrams per recvmmsg), and those never show on the descriptor, so
  // a second frame that arrived with the first would wait for the next datagram.
  // receive() with a zero timeout never waits either.
  return bus.receive(out, std::chrono::microseconds(0)) == can::Status::kOk;
}

std::uint32_t encoderCounts(double motor_angle_rad, double counts_per_rev) {
  const double counts = std::floor(motor_angle_rad / (2.0 * M_PI) * counts_per_rev);
  return static_cast<std::uint32_t>(static_cast<std::int64_t>(counts));
}

AmplifierBankConfig firmwareReferenceBank(int count, std::uint8_t first_node_id) {
  AmplifierBankConfig c;
  for (int i = 0; i < count; ++i) {
    kiwi_servo_config_t a;
    kiwi_servo_default_config(&a, static_cast<std::uint8_t>(first_node_id + i));
    c.amplifiers.push_back(a);
  }
  c.motor.resistance_ohm = 1.0;
  c.motor.inductance_H = 0.2e-3;
  c.motor.kphi_V_s_per_rad = 0.03;
  c.motor.gear_ratio = 1.0;
  c.battery_open_circuit_V = 24.0;
  c.battery_internal_resistance_ohm = 0.0;
  c.own_rotors = true;
  c.rotor.inertia_kg_m2 = 3e-5;
  c.rotor.viscous_Nm_s_per_rad = 1e-6;
  return c;
}

std::string validate(const AmplifierBankConfig& c) {
  auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  if (c.amplifiers.empty()) return "amplifiers: at least one amplifier needed";
  const kiwi_servo_config_t& first = c.amplifiers.front();
  for (std::size_t i = 0; i < c.amplifiers.size(); ++i) {
    const kiwi_servo_config_t& a = c.amplifiers[i];
    const std::string at = "amplifiers[" + std::to_string(i) + "]";
    if (a.control_rate_hz == 0 || a.pwm_rate_hz % a.control_rate_hz != 0 || a.pwm_rate_hz < a.control_rate_hz)
      return at + ".pwm_rate_hz: " + std::to_string(a.pwm_rate_hz) + " is not a multiple of control_rate_hz " +
             std::to_string(a.control_rate_hz);
    if (a.control_rate_hz != first.control_rate_hz || a.pwm_rate_hz != first.pwm_rate_hz)
      return at + ": control and PWM rates differ from amplifiers[0]'s (one bank steps them together)";
    for (std::size_t j = 0; j < i; ++j)
      if (c.amplifiers[j].node_id == a.node_id) return at + ".node_id: " + std::to_string(a.node_id) + " used twice";
  }
  if (!positive(c.motor.resistance_ohm)) return "motor.resistance_ohm: must be > 0";
  if (!positive(c.motor.inductance_H)) return "motor.inductance_H: must be > 0";
  if (!positive(c.motor.kphi_V_s_per_rad)) return "motor.kphi_V_s_per_rad: must be > 0";
  if (!positive(c.motor.gear_ratio)) return "motor.gear_ratio: must be > 0";
  if (!positive(c.battery_open_circuit_V)) return "battery_open_circuit_V: must be > 0";
  if (!(c.battery_internal_resistance_ohm >= 0.0) || !std::isfinite(c.battery_internal_resistance_ohm))
    return "battery_internal_resistance_ohm: must be >= 0";
  if (c.own_rotors && !positive(c.rotor.inertia_kg_m2)) return "rotor.inertia_kg_m2: must be > 0";
  if (c.own_rotors && (!(c.rotor.viscous_Nm_s_per_rad >= 0.0) || !std::isfinite(c.rotor.viscous_Nm_s_per_rad)))
    return "rotor.viscous_Nm_s_per_rad: must be >= 0";
  return {};
}

std::unique_ptr<AmplifierBank> AmplifierBank::create(const AmplifierBankConfig& config, can::Transport* bus,
                                                     std::string* error) {
  auto fail = [error](const std::string& why) -> std::unique_ptr<AmplifierBank> {
    if (error) *error = why;
    return nullptr;
  };
  const std::string bad = validate(config);
  if (!bad.empty()) return fail(bad);
  std::unique_ptr<AmplifierBank> bank(new AmplifierBank(config, bus));
  for (int i = 0; i < bank->size(); ++i) {
    const kiwi_servo_status_t status = kiwi_servo_init(&bank->amplifiers_[i], &config.amplifiers[i], &bank->hals_[i]);
    if (status != KIWI_SERVO_OK)
      return fail("the firmware rejected the configuration of amplifier " + std::to_string(i + 1) + " (node " +
                  std::to_string(config.amplifiers[i].node_id) + "; kiwi_servo_init returned " +
                  std::to_string(status) + ")");
  }
  return bank;
}

AmplifierBank::AmplifierBank(const AmplifierBankConfig& config, can::Transport* bus)
    : config_(config),
      bus_(bus),
      bus_voltage_V_(config.battery_open_circuit_V),
      step_ns_(1000000000LL / config.amplifiers.front().control_rate_hz),
      pwm_per_step_(static_cast<int>(config.amplifiers.front().pwm_rate_hz / config.amplifiers.front().control_rate_hz)) {
  const std::size_t n = config.amplifiers.size();
  bindings_.resize(n);
  amplifiers_.resize(n);
  motors_.resize(n);
  rotors_.assign(n, config.rotor);
  wheel_angle_rad_.assign(n, 0.0);
  wheel_speed_rad_s_.assign(n, 0.0);
  wheel_torque_Nm_.assign(n, 0.0);
  torque_sum_Nm_.assign(n, 0.0);
  silence_until_ns_.assign(n, 0);
  encoder_fault_until_ns_.assign(n, 0);
  overcurrent_until_ns_.assign(n, 0);
  power_off_until_ns_.assign(n, 0);
  powered_off_.assign(n, false);
  connected_.assign(n, true);
  current_override_.assign(n, false);
  current_override_A_.assign(n, 0.0f);
  hals_.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    bindings_[i] = Binding{this, static_cast<int>(i)};
    hals_.push_back(makeHal(static_cast<int>(i)));
  }
}

kiwi_servo_hal_t AmplifierBank::makeHal(int i) {
  kiwi_servo_hal_t h;
  h.user = &bindings_[i];
  h.set_pwm_duty = [](void* u, float a, float b) {
    MotorState& m = bankOf(u).motors_[indexOf(u)];
    m.duty_a = a;
    m.duty_b = b;
  };
  h.set_bridge_enabled = [](void* u, bool on) { bankOf(u).motors_[indexOf(u)].bridge_enabled = on; };
  h.read_current_A = [](void* u) {
    AmplifierBank& b = bankOf(u);
    const int w = indexOf(u);
    if (b.current_override_[w]) return b.current_override_A_[w];
    double i = b.motors_[w].current_A;
    // Injected over-current: the sensor reads twice the trip level (sign of the current).
    if (b.active(b.overcurrent_until_ns_[w])) i += (i < 0.0 ? -2.0 : 2.0) * b.config_.amplifiers[w].overcurrent_trip_A;
    return static_cast<float>(i);
  };
  h.read_bus_voltage_V = [](void* u) { return static_cast<float>(bankOf(u).bus_voltage_V_); };
  h.read_encoder = [](void* u, std::uint32_t* counts) {
    AmplifierBank& b = bankOf(u);
    *counts = b.encoderCounts(indexOf(u));
    return !b.active(b.encoder_fault_until_ns_[indexOf(u)]);  // injected: broken encoder line
  };
  h.can_transmit = [](void* u, const kiwi_can_frame_t* frame) {
    AmplifierBank& b = bankOf(u);
    if (b.bus_ == nullptr) return true;  // no bus: the frame goes nowhere
    if (b.active(b.silence_until_ns_[indexOf(u)]) || !b.connected_[indexOf(u)]) {
      // A dead transceiver or a cut cable: the firmware believes the frame went out.
      ++b.fault_counters_.frames_silenced;
      return true;
    }
    return b.transmit(*frame);
  };
  h.set_fault_line = [](void* u, bool asserted) { bankOf(u).motors_[indexOf(u)].fault_line = asserted; };
  h.now_us = [](void* u) { return static_cast<std::uint32_t>(static_cast<std::uint64_t>(bankOf(u).time_ns_ / 1000)); };
  return h;
}

std::uint32_t AmplifierBank::encoderCounts(int i) const {
  return sim::encoderCounts(config_.motor.gear_ratio * wheel_angle_rad_[i], config_.amplifiers[i].encoder_counts_per_rev);
}

void AmplifierBank::electricalSubstep(double dt_s) {
  const DcMotorParams& motor = config_.motor;
  const double r_a = motor.resistance_ohm;
  const double k_phi = motor.kphi_V_s_per_rad;
  const double decay = std::exp(-r_a * dt_s / motor.inductance_H);
  // Battery: the bridges draw I_supply = Σ (duty_a − duty_b) i (average model; the
  // freewheel diodes return |i| while a bridge is off).
  double supply_A = 0.0;
  for (const MotorState& m : motors_)
    supply_A += m.bridge_enabled ? (m.duty_a - m.duty_b) * m.current_A : -std::abs(m.current_A);
  const double v_bus = config_.battery_open_circuit_V - config_.battery_internal_resistance_ohm * supply_A;
  for (int i = 0; i < size(); ++i) {
    MotorState& m = motors_[i];
    const double shaft_rad_s = motor.gear_ratio * wheel_speed_rad_s_[i];
    const double emf_V = k_phi * shaft_rad_s;
    double mean_A;
    if (m.bridge_enabled) {
      const double v = (m.duty_a - m.duty_b) * v_bus;
      const double i_ss = (v - emf_V) / r_a;
      const double next = i_ss + (m.current_A - i_ss) * decay;
      // exact mean of the exponential over the sub-step
      mean_A = i_ss + (m.current_A - i_ss) * (1.0 - decay) * motor.inductance_H / (r_a * dt_s);
      m.current_A = next;
    } else if (m.current_A != 0.0 || std::abs(emf_V) > v_bus) {
      // Bridge off: the diodes clamp the terminals to the rails while current flows.
      const double direction = m.current_A != 0.0 ? (m.current_A > 0.0 ? 1.0 : -1.0)
                                                  : (emf_V > 0.0 ? -1.0 : 1.0);
      const double v = -direction * v_bus;
      const double i_ss = (v - emf_V) / r_a;
      double next = i_ss + (m.current_A - i_ss) * decay;
      if ((next > 0.0) != (direction > 0.0)) next = 0.0;  // diodes block the reverse current
      mean_A = 0.5 * (m.current_A + next);
      m.current_A = next;
    } else {
      mean_A = 0.0;
    }
    const double torque_Nm = motor.gear_ratio * k_phi * mean_A;
    if (config_.own_rotors) {
      // The rotor over this sub-step (semi-implicit Euler): the next sub-step's back-EMF
      // sees the new speed.
      const RotorParams& r = rotors_[i];
      wheel_speed_rad_s_[i] += (torque_Nm - r.viscous_Nm_s_per_rad * wheel_speed_rad_s_[i]) / r.inertia_kg_m2 * dt_s;
      wheel_angle_rad_[i] += wheel_speed_rad_s_[i] * dt_s;
    }
    torque_sum_Nm_[i] += torque_Nm;
  }
  bus_voltage_V_ = v_bus;
}

bool AmplifierBank::transmit(const kiwi_can_frame_t& frame) {
  if (active(drop_until_ns_) && chance(drop_probability_)) {
    ++fault_counters_.frames_dropped;
    return true;  // lost on the wire: the sender's controller saw no error
  }
  const int copies = active(duplicate_until_ns_) && chance(duplicate_probability_) ? 2 : 1;
  for (int k = 0; k < copies; ++k) {
    if (bus_->send(frame) != can::Status::kOk) {
      ++frames_refused_;
      return false;
    }
    ++frames_sent_;
  }
  if (copies == 2) ++fault_counters_.frames_duplicated;
  return true;
}

void AmplifierBank::sendOneGarbageFrame() {
  // Junk a misbehaving device puts on the bus. Every kind must be ignored (and counted)
  // by the master: ids nobody owns, our TPDO/heartbeat/EMCY ids with a DLC the protocol
  // never uses, remote and extended frames. (A frame corrupted on the wire never arrives:
  // CAN's CRC discards it, which dropFrames() models.)
  std::uniform_int_distribution<int> kind(0, 2), byte(0, 255), node(0, size() - 1);
  kiwi_can_frame_t f{};
  for (int b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(byte(rng_));
  const std::uint8_t id = config_.amplifiers[node(rng_)].node_id;
  switch (kind(rng_)) {
    case 0:  // unknown ids: node ids 64..127 of every function code
      f.id = static_cast<std::uint32_t>((byte(rng_) & 0xF) << 7) | (64u + (byte(rng_) & 0x3F));
      f.dlc = static_cast<std::uint8_t>(byte(rng_) % 9);
      break;
    case 1: {  // our ids, wrong length (TPDO1 8, TPDO2 8, heartbeat 1, EMCY 8 are right)
      static const std::uint32_t functions[] = {KIWI_CO_COB_TPDO1, KIWI_CO_COB_TPDO2, KIWI_CO_COB_HEARTBEAT,
                                                KIWI_CO_COB_EMCY};
      const std::uint32_t function = functions[byte(rng_) % 4];
      f.id = function + id;
      f.dlc = function == KIWI_CO_COB_HEARTBEAT ? static_cast<std::uint8_t>(2 + byte(rng_) % 7)
                                                : static_cast<std::uint8_t>(byte(rng_) % 8);
      break;
    }
    default:  // remote / extended frames
      if (byte(rng_) & 1) {
        f.id = KIWI_CO_COB_TPDO1 + id;
        f.flags = KIWI_CAN_FLAG_RTR;
        f.dlc = 0;
      } else {
        f.id = (static_cast<std::uint32_t>(byte(rng_)) << 21) | (KIWI_CO_COB_TPDO1 + id);
        f.flags = KIWI_CAN_FLAG_EXTENDED;
        f.dlc = 8;
      }
  }
  if (bus_->send(f) == can::Status::kOk) ++fault_counters_.garbage_sent;
}

void AmplifierBank::updatePower() {
  for (int i = 0; i < size(); ++i) {
    if (!powered_off_[i] || active(power_off_until_ns_[i])) continue;
    // Power back: the firmware boots as after reset (boot-up heartbeat, Pre-operational).
    powered_off_[i] = false;
    kiwi_servo_init(&amplifiers_[i], &config_.amplifiers[i], &hals_[i]);
    ++fault_counters_.restarts;
  }
}

void AmplifierBank::powerOff(int i, std::int64_t until_ns) {
  powered_off_[i] = true;
  power_off_until_ns_[i] = until_ns;
  MotorState& m = motors_[i];
  m.bridge_enabled = false;  // no supply: the gate drivers are off, the motor coasts
  m.duty_a = m.duty_b = 0.5;
}

void AmplifierBank::dropFrames(double probability, std::int64_t until_ns) {
  drop_until_ns_ = until_ns;
  drop_probability_ = probability;
}

void AmplifierBank::duplicateFrames(double probability, std::int64_t until_ns) {
  duplicate_until_ns_ = until_ns;
  duplicate_probability_ = probability;
}

void AmplifierBank::sendGarbage(double rate_hz, std::int64_t until_ns) {
  garbage_until_ns_ = until_ns;
  garbage_rate_Hz_ = rate_hz;
  garbage_due_ = 0.0;
}

void AmplifierBank::clearFaults() {
  std::fill(silence_until_ns_.begin(), silence_until_ns_.end(), 0);
  std::fill(encoder_fault_until_ns_.begin(), encoder_fault_until_ns_.end(), 0);
  std::fill(overcurrent_until_ns_.begin(), overcurrent_until_ns_.end(), 0);
  for (auto& t : power_off_until_ns_) t = std::min(t, time_ns_);  // powered ones boot now
  drop_until_ns_ = duplicate_until_ns_ = garbage_until_ns_ = 0;
}

void AmplifierBank::overrideCurrentSensor(int i, float current_A) {
  current_override_[i] = true;
  current_override_A_[i] = current_A;
}

void AmplifierBank::step(int control_periods) {
  for (int k = 0; k < control_periods; ++k) stepOnce();
}

void AmplifierBank::stepOnce() {
  updatePower();
  if (bus_ != nullptr) {
    kiwi_can_frame_t frame;
    while (tryReceive(*bus_, frame)) {
      if (active(drop_until_ns_) && chance(drop_probability_)) {
        ++fault_counters_.frames_dropped;
        continue;
      }
      const int copies = active(duplicate_until_ns_) && chance(duplicate_probability_) ? 2 : 1;
      if (copies == 2) ++fault_counters_.frames_duplicated;
      for (int k = 0; k < copies; ++k)
        for (int i = 0; i < size(); ++i)
          if (!powered_off_[i] && connected_[i]) kiwi_servo_on_can_frame(&amplifiers_[i], &frame);
    }
    if (active(garbage_until_ns_)) {
      garbage_due_ += garbage_rate_Hz_ * stepS();
      for (; garbage_due_ >= 1.0; garbage_due_ -= 1.0) sendOneGarbageFrame();
    }
  }
  for (int i = 0; i < size(); ++i)
    if (!powered_off_[i]) kiwi_servo_control_tick(&amplifiers_[i]);

  std::fill(torque_sum_Nm_.begin(), torque_sum_Nm_.end(), 0.0);
  const std::int64_t pwm_ns = step_ns_ / pwm_per_step_;
  const double pwm_s = static_cast<double>(pwm_ns) * 1e-9;
  const std::int64_t start_ns = time_ns_;
  for (int k = 0; k < pwm_per_step_; ++k) {
    time_ns_ = start_ns + k * pwm_ns;
    for (int i = 0; i < size(); ++i)
      if (!powered_off_[i]) kiwi_servo_pwm_tick(&amplifiers_[i]);
    electricalSubstep(pwm_s);
  }
  for (int i = 0; i < size(); ++i) wheel_torque_Nm_[i] = torque_sum_Nm_[i] / pwm_per_step_;
  time_ns_ = start_ns + step_ns_;
}

std::unique_ptr<RealtimeAmplifierBank> RealtimeAmplifierBank::start(const AmplifierBankConfig& config,
                                                                    std::unique_ptr<can::Transport> transport,
                                                                    std::string* error) {
  if (!transport) {
    if (error) *error = "RealtimeAmplifierBank: no transport to run on";
    return nullptr;
  }
  std::unique_ptr<RealtimeAmplifierBank> rt(new RealtimeAmplifierBank());
  rt->transport_ = std::move(transport);
  rt->bank_ = AmplifierBank::create(config, rt->transport_.get(), error);
  if (!rt->bank_) return nullptr;
  rt->thread_ = std::thread([p = rt.get()] { p->run(); });
  return rt;
}

RealtimeAmplifierBank::~RealtimeAmplifierBank() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

void RealtimeAmplifierBank::run() {
  master::PeriodicSchedule schedule(bank_->stepS());
  while (running_) {
    schedule.waitNext();
    std::lock_guard<std::mutex> lock(mutex_);
    bank_->step();
  }
}

}  // namespace sim
}  // namespace kiwi_controller

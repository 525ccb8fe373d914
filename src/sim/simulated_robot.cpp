#include "kiwi_controller/sim/simulated_robot.hpp"

#include "kiwi_controller/sim/bus_master.hpp"
#include "kiwi_controller/core/design_metrics.hpp"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace sim {

namespace {

SimulatedRobot::Hal* hal(void* user) { return static_cast<SimulatedRobot::Hal*>(user); }

}  // namespace

kiwi_servo_config_t SimulatedRobot::amplifierConfigFor(const RobotModel& model,
                                                        const SimParams& params, int wheel) {
  const MotorParams& motor = model.params.motor;
  kiwi_servo_config_t c;
  kiwi_servo_default_config(&c, static_cast<std::uint8_t>(params.first_node_id + wheel));
  c.pwm_rate_Hz = params.pwm_rate_Hz;
  c.control_rate_Hz = params.physics_rate_Hz;
  c.rpdo_timeout_ms = params.rpdo_timeout_ms;
  // Current PI with its zero on the electrical pole R/L, bandwidth ω_c = kp / L.
  c.current_kp_V_per_A = static_cast<float>(params.motor_inductance_H * params.current_loop_bandwidth_rad_s);
  c.current_ki_V_per_As =
      static_cast<float>(motor.armature_resistance_ohm * params.current_loop_bandwidth_rad_s);
  double limit = params.current_limit_A;
  if (limit <= 0.0) limit = motor.current_limit_A;
  if (limit <= 0.0) limit = motor.voltage_V / motor.armature_resistance_ohm;
  c.current_limit_A = static_cast<float>(limit);
  c.overcurrent_trip_A = static_cast<float>(limit * params.overcurrent_trip_factor);
  c.nominal_bus_voltage_V = static_cast<float>(params.battery_open_circuit_V);
  c.encoder_counts_per_rev = params.encoder_counts_per_rev;
  // An impossible jump = three times the no-load speed in one control period.
  const double no_load_rad_s = motor.voltage_V / motor.speed_constant_Vs_per_rad;
  const double max_step = 3.0 * no_load_rad_s / params.physics_rate_Hz *
                          params.encoder_counts_per_rev / (2.0 * M_PI);
  c.encoder_max_step_inc = static_cast<std::uint32_t>(std::max(8.0, std::ceil(max_step)));
  c.velocity_gains.type = KIWI_SERVO_CTRL_PI;
  c.velocity_gains.kp = static_cast<float>(params.velocity_kp_A_per_rad_s);
  c.velocity_gains.ki = static_cast<float>(params.velocity_ki_A_per_rad);
  c.velocity_gains.kd = 0.0f;
  c.velocity_limit_rad_s = static_cast<float>(1.2 * no_load_rad_s);
  c.following_error_limit_inc = params.encoder_counts_per_rev;
  // Commissioned fault reaction (docs/faults.md): each wheel ramps its rim at the robot's
  // smallest braking deceleration a_min (the ξ = 0 section's shortest ray, eq. 56), the
  // most any direction of the floor allows, and holds standstill for as long as the robot
  // needs to stop from its top rim speed at a_min before the bridge opens. After an encoder
  // fault the ramp runs on the back-EMF speed from the motor's own R, kφ and L.
  const double a_min_mps2 = extremeAccelerations(model).min_mps2;
  const WheelParams& w = model.params.wheels[wheel];
  const double top_rim_speed_mps = model.rim_speed_limit_mps.maxCoeff();
  if (a_min_mps2 > 0.0) {
    c.quick_stop_decel_rad_s2 = static_cast<float>(a_min_mps2 / w.radius_m * motor.gear_ratio);
    c.fault_reaction_hold_ms = static_cast<std::uint32_t>(std::ceil(1000.0 * top_rim_speed_mps / a_min_mps2)) + 100u;
  }
  c.motor_resistance_ohm = static_cast<float>(motor.armature_resistance_ohm);
  c.motor_kphi_V_s_per_rad = static_cast<float>(motor.speed_constant_Vs_per_rad);
  c.motor_inductance_H = static_cast<float>(params.motor_inductance_H);
  return c;
}

std::unique_ptr<SimulatedRobot> SimulatedRobot::create(const RobotModel& model,
                                                       const SimParams& params,
                                                       can::Transport* bus, std::string* error) {
  auto fail = [error](const std::string& why) -> std::unique_ptr<SimulatedRobot> {
    if (error) *error = why;
    return nullptr;
  };
  if (!model.has_dynamics || model.wheel_count != kSimWheels)
    return fail("robot: the simulator needs exactly three wheels");
  const std::string bad = validate(params);
  if (!bad.empty()) return fail(bad);
  std::unique_ptr<SimulatedRobot> robot(new SimulatedRobot(model, params, bus));
  for (int i = 0; i < kSimWheels; ++i) {
    const kiwi_servo_config_t config = amplifierConfigFor(model, params, i);
    kiwi_servo_hal_t h;
    h.user = robot->hal_[i].get();
    h.set_pwm_duty = [](void* u, float a, float b) {
      MotorState& m = hal(u)->robot->motors_[hal(u)->wheel];
      m.duty_a = a;
      m.duty_b = b;
    };
    h.set_bridge_enabled = [](void* u, bool on) {
      hal(u)->robot->motors_[hal(u)->wheel].bridge_enabled = on;
    };
    h.read_current_A = [](void* u) {
      SimulatedRobot* r = hal(u)->robot;
      const int w = hal(u)->wheel;
      double i = r->motors_[w].current_A;
      // Injected over-current: the sensor reads twice the trip level (sign of the current).
      if (r->active(r->overcurrent_until_ns_[w])) i += (i < 0.0 ? -2.0 : 2.0) * r->configs_[w].overcurrent_trip_A;
      return static_cast<float>(i);
    };
    h.read_bus_voltage_V = [](void* u) { return static_cast<float>(hal(u)->robot->bus_voltage_V_); };
    h.read_encoder = [](void* u, std::uint32_t* counts) {
      SimulatedRobot* r = hal(u)->robot;
      *counts = r->encoderCounts(hal(u)->wheel);
      return !r->active(r->encoder_fault_until_ns_[hal(u)->wheel]);  // injected: broken encoder line
    };
    h.can_transmit = [](void* u, const kiwi_can_frame_t* frame) {
      SimulatedRobot* r = hal(u)->robot;
      if (r->bus_ == nullptr) return true;  // no bus: the frame goes nowhere
      if (r->active(r->silence_until_ns_[hal(u)->wheel])) {
        // Injected: a dead transceiver. The firmware believes the frame went out.
        ++r->fault_counters_.frames_silenced;
        return true;
      }
      return r->transmit(*frame);
    };
    h.set_fault_line = [](void* u, bool asserted) {
      hal(u)->robot->motors_[hal(u)->wheel].fault_line = asserted;
    };
    h.now_us = [](void* u) {
      return static_cast<std::uint32_t>(static_cast<std::uint64_t>(hal(u)->robot->time_ns_ / 1000));
    };
    robot->configs_[i] = config;
    robot->hals_[i] = h;
    const kiwi_servo_status_t status = kiwi_servo_init(&robot->amplifiers_[i], &config, &h);
    if (status != KIWI_SERVO_OK)
      return fail("sim.amplifier: the firmware rejected the configuration of wheel " +
                  std::to_string(i + 1) + " (kiwi_servo_init returned " + std::to_string(status) + ")");
  }
  return robot;
}

SimulatedRobot::SimulatedRobot(const RobotModel& model, const SimParams& params, can::Transport* bus)
    : params_(params),
      plant_(model, params.plant),
      bus_(bus),
      bus_voltage_V_(params.battery_open_circuit_V),
      step_ns_(1000000000LL / params.physics_rate_Hz),
      pwm_per_step_(static_cast<int>(params.pwm_rate_Hz / params.physics_rate_Hz)) {
  for (int i = 0; i < kSimWheels; ++i) {
    hal_[i] = std::make_unique<Hal>();
    hal_[i]->robot = this;
    hal_[i]->wheel = i;
  }
  PlantState start;
  start.pose = params.initial_pose;
  plant_.setState(start);
}

std::uint32_t SimulatedRobot::encoderCounts(int wheel) const {
  const double gear = plant_.model().params.motor.gear_ratio;
  const double motor_angle = gear * plant_.state().wheel_angle_rad(wheel);
  const double counts = std::floor(motor_angle / (2.0 * M_PI) * params_.encoder_counts_per_rev);
  // two's-complement wrap of a free-running 32-bit counter
  return static_cast<std::uint32_t>(static_cast<std::int64_t>(counts));
}

void SimulatedRobot::electricalSubstep(double dt_s, std::array<double, kSimWheels>& torque_sum_Nm) {
  const MotorParams& motor = plant_.model().params.motor;
  const double r_a = motor.armature_resistance_ohm;
  const double k_phi = motor.speed_constant_Vs_per_rad;
  const double decay = std::exp(-r_a * dt_s / params_.motor_inductance_H);
  // Battery: the bridges draw I_supply = Σ (duty_a − duty_b) i (average model; the
  // freewheel diodes return |i| while a bridge is off).
  double supply_A = 0.0;
  for (const MotorState& m : motors_)
    supply_A += m.bridge_enabled ? (m.duty_a - m.duty_b) * m.current_A : -std::abs(m.current_A);
  const double v_bus = params_.battery_open_circuit_V - params_.battery_internal_resistance_ohm * supply_A;
  for (int i = 0; i < kSimWheels; ++i) {
    MotorState& m = motors_[i];
    const double shaft_rad_s = motor.gear_ratio * plant_.state().wheel_speed_rad_s(i);
    const double emf_V = k_phi * shaft_rad_s;
    double mean_A;
    if (m.bridge_enabled) {
      const double v = (m.duty_a - m.duty_b) * v_bus;
      const double i_ss = (v - emf_V) / r_a;
      const double next = i_ss + (m.current_A - i_ss) * decay;
      // exact mean of the exponential over the sub-step
      mean_A = i_ss + (m.current_A - i_ss) * (1.0 - decay) * params_.motor_inductance_H / (r_a * dt_s);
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
    torque_sum_Nm[i] += motor.gear_ratio * k_phi * mean_A;
  }
  bus_voltage_V_ = v_bus;
}

bool SimulatedRobot::transmit(const kiwi_can_frame_t& frame) {
  if (active(drop_until_ns_) && chance(drop_probability_)) {
    ++fault_counters_.frames_dropped;
    return true;  // lost on the wire: the sender's controller saw no error
  }
  const int copies = active(duplicate_until_ns_) && chance(duplicate_probability_) ? 2 : 1;
  for (int k = 0; k < copies; ++k) {
    if (bus_->send(frame) != can::Status::kOk) {
      ++frames_dropped_;
      return false;
    }
    ++frames_sent_;
  }
  if (copies == 2) ++fault_counters_.frames_duplicated;
  return true;
}

void SimulatedRobot::sendGarbage() {
  // Junk a misbehaving device puts on the bus. Every kind must be ignored (and counted)
  // by the master: ids nobody owns, our TPDO/heartbeat/EMCY ids with a DLC the protocol
  // never uses, remote and extended frames. (A frame corrupted on the wire never arrives:
  // CAN's CRC discards it, which the `drop` injection models.)
  std::uniform_int_distribution<int> kind(0, 2), byte(0, 255), node(0, kSimWheels - 1);
  kiwi_can_frame_t f{};
  for (int b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(byte(rng_));
  const std::uint8_t id = static_cast<std::uint8_t>(params_.first_node_id + node(rng_));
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

void SimulatedRobot::updatePower() {
  for (int i = 0; i < kSimWheels; ++i) {
    if (!powered_off_[i] || active(power_off_until_ns_[i])) continue;
    // Power back: the firmware boots as after reset (boot-up heartbeat, Pre-operational).
    powered_off_[i] = false;
    kiwi_servo_init(&amplifiers_[i], &configs_[i], &hals_[i]);
    ++fault_counters_.restarts;
  }
}

void SimulatedRobot::injectFault(const FaultCommand& c) {
  const std::int64_t until = time_ns_ + static_cast<std::int64_t>(c.duration_s * 1e9);
  using Kind = FaultCommand::Kind;
  switch (c.kind) {
    case Kind::kSilence: silence_until_ns_[c.wheel] = until; break;
    case Kind::kEncoder: encoder_fault_until_ns_[c.wheel] = until; break;
    case Kind::kOvercurrent: overcurrent_until_ns_[c.wheel] = until; break;
    case Kind::kRestart: {
      powered_off_[c.wheel] = true;
      power_off_until_ns_[c.wheel] = until;
      MotorState& m = motors_[c.wheel];
      m.bridge_enabled = false;  // no supply: the gate drivers are off, the motor coasts
      m.duty_a = m.duty_b = 0.5;
      break;
    }
    case Kind::kDrop:
      drop_until_ns_ = until;
      drop_probability_ = c.probability;
      break;
    case Kind::kDuplicate:
      duplicate_until_ns_ = until;
      duplicate_probability_ = c.probability;
      break;
    case Kind::kGarbage:
      garbage_until_ns_ = until;
      garbage_rate_Hz_ = c.rate_Hz;
      garbage_due_ = 0.0;
      break;
    case Kind::kClear:
      silence_until_ns_.fill(0);
      encoder_fault_until_ns_.fill(0);
      overcurrent_until_ns_.fill(0);
      for (auto& t : power_off_until_ns_) t = std::min(t, time_ns_);  // powered ones boot now
      drop_until_ns_ = duplicate_until_ns_ = garbage_until_ns_ = 0;
      break;
  }
}

void SimulatedRobot::step() {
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
        for (int i = 0; i < kSimWheels; ++i)
          if (!powered_off_[i]) kiwi_servo_on_can_frame(&amplifiers_[i], &frame);
    }
    if (active(garbage_until_ns_)) {
      garbage_due_ += garbage_rate_Hz_ * stepS();
      for (; garbage_due_ >= 1.0; garbage_due_ -= 1.0) sendGarbage();
    }
  }
  for (int i = 0; i < kSimWheels; ++i)
    if (!powered_off_[i]) kiwi_servo_control_tick(&amplifiers_[i]);

  std::array<double, kSimWheels> torque_sum_Nm{};
  const std::int64_t pwm_ns = step_ns_ / pwm_per_step_;
  const double pwm_s = static_cast<double>(pwm_ns) * 1e-9;
  const std::int64_t start_ns = time_ns_;
  for (int k = 0; k < pwm_per_step_; ++k) {
    time_ns_ = start_ns + k * pwm_ns;
    for (int i = 0; i < kSimWheels; ++i)
      if (!powered_off_[i]) kiwi_servo_pwm_tick(&amplifiers_[i]);
    electricalSubstep(pwm_s, torque_sum_Nm);
  }
  Eigen::Vector3d torque_Nm;
  for (int i = 0; i < kSimWheels; ++i) torque_Nm(i) = torque_sum_Nm[i] / pwm_per_step_;
  plant_.step(stepS(), torque_Nm);
  time_ns_ = start_ns + step_ns_;
}

}  // namespace sim
}  // namespace kiwi_controller

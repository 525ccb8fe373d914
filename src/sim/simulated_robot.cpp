#include "kiwi_controller/sim/simulated_robot.hpp"

#include "kiwi_controller/sim/bus_master.hpp"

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
      return static_cast<float>(hal(u)->robot->motors_[hal(u)->wheel].current_A);
    };
    h.read_bus_voltage_V = [](void* u) { return static_cast<float>(hal(u)->robot->bus_voltage_V_); };
    h.read_encoder = [](void* u, std::uint32_t* counts) {
      *counts = hal(u)->robot->encoderCounts(hal(u)->wheel);
      return true;
    };
    h.can_transmit = [](void* u, const kiwi_can_frame_t* frame) {
      SimulatedRobot* r = hal(u)->robot;
      if (r->bus_ == nullptr) return true;  // no bus: the frame goes nowhere
      const can::Status s = r->bus_->send(*frame);
      if (s == can::Status::kOk) {
        ++r->frames_sent_;
        return true;
      }
      ++r->frames_dropped_;
      return false;
    };
    h.set_fault_line = [](void* u, bool asserted) {
      hal(u)->robot->motors_[hal(u)->wheel].fault_line = asserted;
    };
    h.now_us = [](void* u) {
      return static_cast<std::uint32_t>(static_cast<std::uint64_t>(hal(u)->robot->time_ns_ / 1000));
    };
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

void SimulatedRobot::step() {
  if (bus_ != nullptr) {
    kiwi_can_frame_t frame;
    while (tryReceive(*bus_, frame)) {
      for (kiwi_servo_t& amp : amplifiers_) kiwi_servo_on_can_frame(&amp, &frame);
    }
  }
  for (kiwi_servo_t& amp : amplifiers_) kiwi_servo_control_tick(&amp);

  std::array<double, kSimWheels> torque_sum_Nm{};
  const std::int64_t pwm_ns = step_ns_ / pwm_per_step_;
  const double pwm_s = static_cast<double>(pwm_ns) * 1e-9;
  const std::int64_t start_ns = time_ns_;
  for (int k = 0; k < pwm_per_step_; ++k) {
    time_ns_ = start_ns + k * pwm_ns;
    for (kiwi_servo_t& amp : amplifiers_) kiwi_servo_pwm_tick(&amp);
    electricalSubstep(pwm_s, torque_sum_Nm);
  }
  Eigen::Vector3d torque_Nm;
  for (int i = 0; i < kSimWheels; ++i) torque_Nm(i) = torque_sum_Nm[i] / pwm_per_step_;
  plant_.step(stepS(), torque_Nm);
  time_ns_ = start_ns + step_ns_;
}

}  // namespace sim
}  // namespace kiwi_controller

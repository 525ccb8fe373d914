#include "kiwi_controller/sim/simulated_robot.hpp"

#include "kiwi_controller/core/design_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace kiwi_controller {
namespace sim {

kiwi_servo_config_t SimulatedRobot::amplifierConfigFor(const RobotModel& model,
                                                        const SimParams& params, int wheel) {
  const MotorParams& motor = model.params.motor;
  kiwi_servo_config_t c;
  kiwi_servo_default_config(&c, static_cast<std::uint8_t>(params.first_node_id + wheel));
  c.pwm_rate_hz = params.pwm_rate_hz;
  c.control_rate_hz = params.physics_rate_hz;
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
  const double max_step = 3.0 * no_load_rad_s / params.physics_rate_hz *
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
  c.rated_torque_mNm = static_cast<std::uint32_t>(std::lround(1000.0 * ratedMotorTorque_Nm(motor)));
  return c;
}

AmplifierBankConfig SimulatedRobot::amplifierBankConfigFor(const RobotModel& model, const SimParams& params) {
  const MotorParams& motor = model.params.motor;
  AmplifierBankConfig c;
  for (int i = 0; i < kSimWheels; ++i) c.amplifiers.push_back(amplifierConfigFor(model, params, i));
  c.motor.resistance_ohm = motor.armature_resistance_ohm;
  c.motor.inductance_H = params.motor_inductance_H;
  c.motor.kphi_V_s_per_rad = motor.speed_constant_Vs_per_rad;
  c.motor.gear_ratio = motor.gear_ratio;
  c.battery_open_circuit_V = params.battery_open_circuit_V;
  c.battery_internal_resistance_ohm = params.battery_internal_resistance_ohm;
  c.own_rotors = false;  // the plant is the mechanics
  return c;
}

master::MasterConfig SimulatedRobot::masterConfigFor(const RobotModel& model, const SimParams& params) {
  master::MasterConfig c;  // its defaults already hold three drives: set each one
  c.node_ids.resize(kSimWheels);
  c.scaling.resize(kSimWheels);
  for (int i = 0; i < kSimWheels; ++i) {
    c.node_ids[i] = static_cast<std::uint8_t>(params.first_node_id + i);
    c.scaling[i].wheel_radius_m = model.params.wheels[i].radius_m;
    c.scaling[i].gear_ratio = model.params.motor.gear_ratio;
    c.scaling[i].rated_torque_Nm = ratedMotorTorque_Nm(model.params.motor);
    c.scaling[i].encoder_counts_per_rev = params.encoder_counts_per_rev;
  }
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
  std::unique_ptr<SimulatedRobot> robot(new SimulatedRobot(model, params));
  std::string why;
  robot->bank_ = AmplifierBank::create(amplifierBankConfigFor(model, params), bus, &why);
  if (!robot->bank_) return fail("sim.amplifier: " + why);
  return robot;
}

SimulatedRobot::SimulatedRobot(const RobotModel& model, const SimParams& params)
    : params_(params), plant_(model, params.plant),
      friction_map_(params.friction_regions, model.params.friction_coefficient) {
  PlantState start;
  start.pose = params.initial_pose;
  plant_.setState(start);
  if (params.imu.enabled)
    imu_ = std::make_unique<ImuModel>(params.imu, params.physics_rate_hz, model.params.gravity_mps2);
}

std::uint32_t SimulatedRobot::encoderCounts(int wheel) const {
  const double gear = plant_.model().params.motor.gear_ratio;
  return sim::encoderCounts(gear * plant_.state().wheel_angle_rad(wheel), params_.encoder_counts_per_rev);
}

std::string SimulatedRobot::injectFault(const FaultCommand& c) {
  const std::int64_t until = bank_->timeNs() + static_cast<std::int64_t>(c.duration_s * 1e9);
  using Kind = FaultCommand::Kind;
  const bool imu_kind = c.kind == Kind::kImuNan || c.kind == Kind::kImuFreeze || c.kind == Kind::kImuSilence ||
                        c.kind == Kind::kImuSaturate;
  if (imu_kind && !imu_) return "the simulator has no IMU (sim.imu.enabled: false)";
  switch (c.kind) {
    case Kind::kSilence: bank_->silence(c.wheel, until); break;
    case Kind::kEncoder: bank_->breakEncoder(c.wheel, until); break;
    case Kind::kOvercurrent: bank_->overcurrent(c.wheel, until); break;
    case Kind::kRestart: bank_->powerOff(c.wheel, until); break;
    case Kind::kDrop: bank_->dropFrames(c.probability, until); break;
    case Kind::kDuplicate: bank_->duplicateFrames(c.probability, until); break;
    case Kind::kGarbage: bank_->sendGarbage(c.rate_hz, until); break;
    case Kind::kImuNan: imu_fault_until_ns_[0] = until; break;
    case Kind::kImuFreeze: imu_fault_until_ns_[1] = until; break;
    case Kind::kImuSilence: imu_fault_until_ns_[2] = until; break;
    case Kind::kImuSaturate: imu_fault_until_ns_[3] = until; break;
    case Kind::kClear:
      bank_->clearFaults();
      for (std::int64_t& t : imu_fault_until_ns_) t = 0;
      break;
  }
  return {};
}

void SimulatedRobot::emitImu() {
  const std::int64_t now = bank_->timeNs();
  auto active = [&](int k) { return now <= imu_fault_until_ns_[k]; };
  if (active(2)) return;  // imu_silence
  imu_message_due_ = true;
  if (active(1) && imu_emitted_any_) return;  // imu_freeze: the last message again
  imu_message_ = imu_->reading();
  imu_emitted_any_ = true;
  if (active(1)) return;  // frozen from the first message on
  if (active(0)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    imu_message_.angular_velocity_rad_s.setConstant(nan);
    imu_message_.linear_acceleration_mps2.setConstant(nan);
  } else if (active(3)) {
    imu_message_.angular_velocity_rad_s.setConstant(params_.imu.noise.gyro_full_scale_rad_s);
    imu_message_.linear_acceleration_mps2.setConstant(params_.imu.noise.accel_full_scale_mps2);
    imu_message_.saturated = true;
  }
}

void SimulatedRobot::step() {
  // The plant stands still while the amplifiers run their control period on its state.
  for (int i = 0; i < kSimWheels; ++i)
    bank_->setWheelMotion(i, plant_.state().wheel_angle_rad(i), plant_.state().wheel_speed_rad_s(i));
  const double step_s = bank_->stepS();
  bank_->step();
  Eigen::Vector3d torque_Nm;
  for (int i = 0; i < kSimWheels; ++i) torque_Nm(i) = bank_->wheelTorque_Nm(i);
  if (!friction_map_.empty()) {  // no regions: the plant keeps the YAML's μ, untouched
    friction_map_.wheelFriction(plant_.model(), plant_.state().pose, wheel_mu_);
    plant_.setWheelFriction(wheel_mu_);
  }
  const double omega_start = plant_.state().twist.z();
  plant_.step(step_s, torque_Nm);
  imu_message_due_ = false;
  if (imu_ && imu_->addStep(omega_start, plant_.state().twist.z(), plant_.contacts().cog_acceleration,
                            plant_.model().params.cog_m.head<2>(), bank_->timeNs()))
    emitImu();
}

}  // namespace sim
}  // namespace kiwi_controller

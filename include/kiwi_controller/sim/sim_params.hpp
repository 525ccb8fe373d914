// Simulator parameters that are not in the robot YAML (the `sim:` section of
// config/sim.yaml, or the node's `~sim` parameter). Physical robot values (geometry, mass,
// inertia, CoG, μ, motor R, kφ, gear, voltage, current limit) come from the robot YAML.
#pragma once

#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/sim/friction_map.hpp"
#include "kiwi_controller/sim/imu_model.hpp"
#include "kiwi_controller/sim/plant.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace sim {

struct SimParams {
  PlantParams plant;                       ///< sim.wheel_inertia_kgm2
  std::uint32_t physics_rate_hz = 1000;    ///< rigid-body step = amplifier control rate (≥ 1 kHz)
  std::uint32_t pwm_rate_hz = 20000;       ///< amplifier current loop; electrical sub-steps
  double motor_inductance_H = 2.0e-3;      ///< armature inductance L
  std::uint32_t encoder_counts_per_rev = 16384;  ///< quadrature increments per motor revolution
  double battery_open_circuit_V = 25.2;    ///< V_oc (6S Li-ion, full)
  double battery_internal_resistance_ohm = 0.05;  ///< R_int: V_bus = V_oc − R_int · I_supply
  /// Current PI designed for this closed-loop bandwidth: kp = L ω_c, ki = R ω_c (the zero
  /// cancels the electrical pole R/L, as the firmware's defaults do).
  double current_loop_bandwidth_rad_s = 3000.0;
  double velocity_kp_A_per_rad_s = 8.0;    ///< motor-shaft velocity PI, proportional
  double velocity_ki_A_per_rad = 80.0;     ///< motor-shaft velocity PI, integral
  /// Amplifier current limit [A]; 0 = the robot YAML's motor.current_limit (or, when that
  /// is 0 too, the stall current V/R).
  double current_limit_A = 0.0;
  double overcurrent_trip_factor = 1.5;    ///< trip level = factor × current limit
  std::uint32_t rpdo_timeout_ms = 100;     ///< amplifier watchdog
  std::uint8_t first_node_id = 1;          ///< wheel i has node id first_node_id + i
  Eigen::Vector3d initial_pose = Eigen::Vector3d::Zero();  ///< x, y [m], θ [rad] in odom
  /// sim.friction_regions: the floor's μ by region (friction_map.hpp); empty = the robot
  /// YAML's μ everywhere.
  std::vector<FrictionRegion> friction_regions;
  ImuParams imu;                           ///< sim.imu (imu_model.hpp); disabled by default
};

struct SimParamsResult {
  SimParams params;
  std::string error;  ///< one line naming the key, e.g. "sim.motor_inductance_H: must be > 0 (got 0)"
  bool ok() const { return error.empty(); }
};

/// Reads the keys under "sim." (all optional; unknown keys are errors) and validates.
SimParamsResult parseSimParams(const FlatConfig& config);

/// Empty when consistent, else one line naming the first bad key.
std::string validate(const SimParams& params);

}  // namespace sim
}  // namespace kiwi_controller

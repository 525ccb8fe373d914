#include "kiwi_controller/sim/sim_params.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <map>
#include <sstream>

namespace kiwi_controller {
namespace sim {
namespace {

bool parseDouble(const std::string& text, double& out) {
  errno = 0;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && errno == 0 && std::isfinite(out);
}

}  // namespace

std::string validate(const SimParams& p) {
  auto positive = [](const char* key, double v) -> std::string {
    return v > 0.0 ? "" : std::string(key) + ": must be > 0 (got " + formatNumber(v) + ")";
  };
  std::string e;
  if (!(p.plant.wheel_inertia_kgm2 > 0.0))
    return "sim.wheel_inertia_kgm2: must be > 0 (got " + formatNumber(p.plant.wheel_inertia_kgm2) + ")";
  if (p.physics_rate_hz < 1000 || p.physics_rate_hz > 3000)
    return "sim.physics_rate_hz: must be in 1000..3000 (the amplifier control rate; got " +
           formatNumber(p.physics_rate_hz) + ")";
  if (p.pwm_rate_hz < 4 * p.physics_rate_hz || p.pwm_rate_hz > 100000 ||
      p.pwm_rate_hz % p.physics_rate_hz != 0)
    return "sim.pwm_rate_hz: must be a multiple of sim.physics_rate_hz, at least 4 times it "
           "and at most 100000 (got " + formatNumber(p.pwm_rate_hz) + ")";
  if (!(e = positive("sim.motor_inductance_H", p.motor_inductance_H)).empty()) return e;
  if (p.encoder_counts_per_rev < 4)
    return "sim.encoder_counts_per_rev: must be >= 4 (got " + formatNumber(p.encoder_counts_per_rev) + ")";
  if (!(e = positive("sim.battery.open_circuit_voltage_V", p.battery_open_circuit_V)).empty()) return e;
  if (!(p.battery_internal_resistance_ohm >= 0.0))
    return "sim.battery.internal_resistance_ohm: must be >= 0 (got " +
           formatNumber(p.battery_internal_resistance_ohm) + ")";
  if (!(e = positive("sim.amplifier.current_loop_bandwidth_rad_s", p.current_loop_bandwidth_rad_s)).empty())
    return e;
  if (!(p.velocity_kp_A_per_rad_s >= 0.0))
    return "sim.amplifier.velocity_kp_A_per_rad_s: must be >= 0 (got " + formatNumber(p.velocity_kp_A_per_rad_s) + ")";
  if (!(p.velocity_ki_A_per_rad >= 0.0))
    return "sim.amplifier.velocity_ki_A_per_rad: must be >= 0 (got " + formatNumber(p.velocity_ki_A_per_rad) + ")";
  if (!(p.current_limit_A >= 0.0))
    return "sim.amplifier.current_limit_A: must be >= 0 (got " + formatNumber(p.current_limit_A) + ")";
  if (!(p.overcurrent_trip_factor > 1.0))
    return "sim.amplifier.overcurrent_trip_factor: must be > 1 (got " + formatNumber(p.overcurrent_trip_factor) + ")";
  if (p.rpdo_timeout_ms > 60000)
    return "sim.amplifier.rpdo_timeout_ms: must be <= 60000 (got " + formatNumber(p.rpdo_timeout_ms) + ")";
  if (p.first_node_id < 1 || p.first_node_id > 125)
    return "sim.first_node_id: must be in 1..125 (got " + formatNumber(p.first_node_id) + ")";
  if (!p.initial_pose.allFinite()) return "sim.initial_pose: must be finite";
  return "";
}

SimParamsResult parseSimParams(const FlatConfig& config) {
  SimParamsResult result;
  SimParams& p = result.params;
  using Setter = std::function<std::string(const std::string& key, const ConfigValue&)>;
  auto number = [](double& target) -> Setter {
    return [&target](const std::string& key, const ConfigValue& v) -> std::string {
      double x = 0.0;
      if (v.kind != ConfigValue::Kind::kScalar || !parseDouble(v.text, x))
        return key + ": must be a number (got '" + v.text + "')";
      target = x;
      return "";
    };
  };
  auto integer = [](auto& target, double max_value) -> Setter {
    return [&target, max_value](const std::string& key, const ConfigValue& v) -> std::string {
      double x = 0.0;
      if (v.kind != ConfigValue::Kind::kScalar || !parseDouble(v.text, x) || x != std::floor(x) ||
          x < 0.0 || x > max_value)
        return key + ": must be a non-negative integer (got '" + v.text + "')";
      target = static_cast<std::remove_reference_t<decltype(target)>>(x);
      return "";
    };
  };
  const std::map<std::string, Setter> setters = {
      {"sim.wheel_inertia_kgm2", number(p.plant.wheel_inertia_kgm2)},
      {"sim.physics_rate_hz", integer(p.physics_rate_hz, 1e6)},
      {"sim.pwm_rate_hz", integer(p.pwm_rate_hz, 1e7)},
      {"sim.motor_inductance_H", number(p.motor_inductance_H)},
      {"sim.encoder_counts_per_rev", integer(p.encoder_counts_per_rev, 1e9)},
      {"sim.battery.open_circuit_voltage_V", number(p.battery_open_circuit_V)},
      {"sim.battery.internal_resistance_ohm", number(p.battery_internal_resistance_ohm)},
      {"sim.amplifier.current_loop_bandwidth_rad_s", number(p.current_loop_bandwidth_rad_s)},
      {"sim.amplifier.velocity_kp_A_per_rad_s", number(p.velocity_kp_A_per_rad_s)},
      {"sim.amplifier.velocity_ki_A_per_rad", number(p.velocity_ki_A_per_rad)},
      {"sim.amplifier.current_limit_A", number(p.current_limit_A)},
      {"sim.amplifier.overcurrent_trip_factor", number(p.overcurrent_trip_factor)},
      {"sim.amplifier.rpdo_timeout_ms", integer(p.rpdo_timeout_ms, 1e6)},
      {"sim.first_node_id", integer(p.first_node_id, 255)},
  };
  for (const auto& [key, value] : config) {
    if (key.rfind("sim.", 0) != 0) continue;
    if (key == "sim.initial_pose") {
      if (value.kind != ConfigValue::Kind::kList || value.items.size() != 3) {
        result.error = key + ": must be a list [x, y, theta]";
        return result;
      }
      for (int i = 0; i < 3; ++i) {
        if (!parseDouble(value.items[i], p.initial_pose(i))) {
          result.error = key + ": must be a list of three numbers (got '" + value.items[i] + "')";
          return result;
        }
      }
      continue;
    }
    const auto it = setters.find(key);
    if (it == setters.end()) {
      // Keys renamed to the package's unit suffix: say the new name, never default silently.
      const std::string lower_hz = key.size() > 3 && key.compare(key.size() - 3, 3, "_Hz") == 0
                                       ? key.substr(0, key.size() - 3) + "_hz"
                                       : std::string();
      result.error = !lower_hz.empty() && setters.count(lower_hz) ? key + ": renamed, set " + lower_hz + " instead"
                                                                   : key + ": unknown key";
      return result;
    }
    result.error = it->second(key, value);
    if (!result.ok()) return result;
  }
  result.error = validate(p);
  return result;
}

}  // namespace sim
}  // namespace kiwi_controller

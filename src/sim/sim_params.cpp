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

bool parseInteger(const std::string& text, long long& out) {
  double x = 0.0;
  if (!parseDouble(text, x) || x != std::floor(x) || std::abs(x) > 1e15) return false;
  out = static_cast<long long>(x);
  return true;
}

const char* const kRegionShape = "must be a list of {polygon: [[x, y], ...], mu: M}";

// One key under sim.friction_regions (flattened: "sim.friction_regions.K.mu",
// "sim.friction_regions.K.polygon.J" = [x, y]).
std::string parseRegionKey(const std::string& key, const ConfigValue& value,
                           std::map<long long, FrictionRegion>& regions,
                           std::map<long long, std::map<long long, Eigen::Vector2d>>& points,
                           std::map<long long, int>& seen) {
  const std::string root = "sim.friction_regions";
  if (key == root) {
    if (value.kind == ConfigValue::Kind::kList && value.items.empty()) return {};
    return root + ": " + kRegionShape;
  }
  const std::string rest = key.substr(root.size() + 1);
  const std::size_t dot = rest.find('.');
  long long k = -1;
  if (!parseInteger(rest.substr(0, dot), k) || k < 0) return root + ": " + kRegionShape;
  const std::string where = root + "[" + std::to_string(k) + "]";
  if (dot == std::string::npos) return where + ": must be {polygon: [[x, y], ...], mu: M}";
  const std::string field = rest.substr(dot + 1);
  regions[k];
  if (field == "mu") {
    double mu = 0.0;
    if (value.kind != ConfigValue::Kind::kScalar || !parseDouble(value.text, mu))
      return where + ".mu: must be a number (got '" + value.text + "')";
    regions[k].mu = mu;
    seen[k] |= 1;
    return {};
  }
  if (field == "polygon") {  // a list of scalars, or empty
    if (!value.items.empty() || value.kind != ConfigValue::Kind::kList)
      return where + ".polygon: must be a list of [x, y] points";
    seen[k] |= 2;
    return {};
  }
  if (field.rfind("polygon.", 0) == 0) {
    long long j = -1;
    if (!parseInteger(field.substr(8), j) || j < 0) return where + ": unknown key '" + field + "'";
    const std::string at = where + ".polygon[" + std::to_string(j) + "]";
    Eigen::Vector2d point;
    if (value.kind != ConfigValue::Kind::kList || value.items.size() != 2 || !parseDouble(value.items[0], point.x()) ||
        !parseDouble(value.items[1], point.y()))
      return at + ": must be [x, y], two numbers in metres";
    points[k][j] = point;
    seen[k] |= 2;
    return {};
  }
  return where + ": unknown key '" + field.substr(0, field.find('.')) + "'";
}

std::string parseVector3(const std::string& key, const ConfigValue& value, Eigen::Vector3d& out, const char* shape) {
  if (value.kind != ConfigValue::Kind::kList || value.items.size() != 3)
    return key + ": must be a list " + shape;
  for (int i = 0; i < 3; ++i)
    if (!parseDouble(value.items[i], out(i)))
      return key + ": must be a list of three numbers (got '" + value.items[i] + "')";
  return {};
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
  if (!(e = validateFrictionRegions(p.friction_regions)).empty()) return e;
  return validate(p.imu, p.physics_rate_hz);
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
  auto boolean = [](bool& target) -> Setter {
    return [&target](const std::string& key, const ConfigValue& v) -> std::string {
      if (v.kind == ConfigValue::Kind::kScalar && (v.text == "true" || v.text == "True")) target = true;
      else if (v.kind == ConfigValue::Kind::kScalar && (v.text == "false" || v.text == "False")) target = false;
      else return key + ": must be true or false (got '" + v.text + "')";
      return "";
    };
  };
  auto text = [](std::string& target) -> Setter {
    return [&target](const std::string& key, const ConfigValue& v) -> std::string {
      if (v.kind != ConfigValue::Kind::kScalar) return key + ": must be a string";
      target = v.text;
      return "";
    };
  };
  ImuNoiseParams& n = p.imu.noise;
  // Keys that are their member's name, written once so that the two cannot drift apart.
#define KIWI_IMU_NOISE_KEY(member) {"sim.imu." #member, number(n.member)}
#define KIWI_AMPLIFIER_KEY(member) {"sim.amplifier." #member, number(p.member)}
  const std::map<std::string, Setter> setters = {
      {"sim.imu.enabled", boolean(p.imu.enabled)},
      {"sim.imu.rate_hz", integer(p.imu.rate_hz, 1e6)},
      {"sim.imu.frame_id", text(p.imu.frame_id)},
      {"sim.imu.publish_tf", boolean(p.imu.publish_tf)},
      {"sim.imu.seed", integer(p.imu.seed, 1e15)},
      KIWI_IMU_NOISE_KEY(gyro_noise_density_rad_s_sqrt_hz),
      KIWI_IMU_NOISE_KEY(gyro_bias_initial_rad_s),
      KIWI_IMU_NOISE_KEY(gyro_bias_random_walk_rad_s2_sqrt_hz),
      KIWI_IMU_NOISE_KEY(gyro_full_scale_rad_s),
      KIWI_IMU_NOISE_KEY(accel_noise_density_mps2_sqrt_hz),
      KIWI_IMU_NOISE_KEY(accel_bias_initial_mps2),
      KIWI_IMU_NOISE_KEY(accel_bias_random_walk_mps3_sqrt_hz),
      KIWI_IMU_NOISE_KEY(accel_full_scale_mps2),
      {"sim.wheel_inertia_kgm2", number(p.plant.wheel_inertia_kgm2)},
      {"sim.physics_rate_hz", integer(p.physics_rate_hz, 1e6)},
      {"sim.pwm_rate_hz", integer(p.pwm_rate_hz, 1e7)},
      {"sim.motor_inductance_H", number(p.motor_inductance_H)},
      {"sim.encoder_counts_per_rev", integer(p.encoder_counts_per_rev, 1e9)},
      {"sim.battery.open_circuit_voltage_V", number(p.battery_open_circuit_V)},
      {"sim.battery.internal_resistance_ohm", number(p.battery_internal_resistance_ohm)},
      KIWI_AMPLIFIER_KEY(current_loop_bandwidth_rad_s),
      KIWI_AMPLIFIER_KEY(velocity_kp_A_per_rad_s),
      KIWI_AMPLIFIER_KEY(velocity_ki_A_per_rad),
      KIWI_AMPLIFIER_KEY(current_limit_A),
      KIWI_AMPLIFIER_KEY(overcurrent_trip_factor),
      {"sim.amplifier.rpdo_timeout_ms", integer(p.rpdo_timeout_ms, 1e6)},
      {"sim.first_node_id", integer(p.first_node_id, 255)},
  };
#undef KIWI_IMU_NOISE_KEY
#undef KIWI_AMPLIFIER_KEY
  std::map<long long, FrictionRegion> regions;
  std::map<long long, std::map<long long, Eigen::Vector2d>> region_points;
  std::map<long long, int> region_seen;  // bit 0: mu, bit 1: polygon
  const std::map<std::string, std::pair<Eigen::Vector3d*, const char*>> vectors = {
      {"sim.initial_pose", {&p.initial_pose, "[x, y, theta]"}},
      {"sim.imu.mount_xyz", {&p.imu.mount_xyz_m, "[x, y, z] in metres"}},
      {"sim.imu.mount_rpy", {&p.imu.mount_rpy_rad, "[roll, pitch, yaw] in radians"}}};
  for (const auto& [key, value] : config) {
    if (key.rfind("sim.", 0) != 0) continue;
    const auto vector = vectors.find(key);
    if (vector != vectors.end()) {
      result.error = parseVector3(key, value, *vector->second.first, vector->second.second);
      if (!result.ok()) return result;
      continue;
    }
    if (key == "sim.friction_regions" || key.rfind("sim.friction_regions.", 0) == 0) {
      result.error = parseRegionKey(key, value, regions, region_points, region_seen);
      if (!result.ok()) return result;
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
  for (const auto& [k, region] : regions) {
    const std::string where = "sim.friction_regions[" + std::to_string(k) + "]";
    if (!(region_seen[k] & 1)) {
      result.error = where + ".mu: missing";
      return result;
    }
    if (!(region_seen[k] & 2)) {
      result.error = where + ".polygon: missing";
      return result;
    }
    FrictionRegion r = region;
    for (const auto& point : region_points[k]) r.polygon.push_back(point.second);
    p.friction_regions.push_back(r);
  }
  result.error = validate(p);
  return result;
}

}  // namespace sim
}  // namespace kiwi_controller

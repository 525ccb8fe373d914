#include "kiwi_controller/core/robot_config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>

namespace kiwi_controller {

namespace {

constexpr const char* kPrefix = "robot.";

// Reads keys out of the flat config, remembering which ones were used, so that the
// unknown ones can be reported afterwards.
class Reader {
 public:
  explicit Reader(const FlatConfig& config) : config_(config) {}

  const std::string& error() const { return error_; }
  bool failed() const { return !error_.empty(); }
  std::vector<std::string>& notes() { return notes_; }

  bool has(const std::string& key) const { return config_.count(kPrefix + key) != 0; }

  // A required number, or the default when `fallback` is given and the key is absent.
  double number(const std::string& key, const double* fallback = nullptr) {
    const std::string full = kPrefix + key;
    used_.insert(full);
    auto it = config_.find(full);
    if (it == config_.end()) {
      if (fallback) {
        notes_.push_back(full + " not set, default " + std::to_string(*fallback));
        return *fallback;
      }
      fail(full + ": missing (required)");
      return 0.0;
    }
    if (it->second.kind != ConfigValue::Kind::kScalar) {
      fail(full + ": expected a number, got a list");
      return 0.0;
    }
    return parse(full, it->second.text);
  }

  std::string text(const std::string& key, const std::string& fallback) {
    const std::string full = kPrefix + key;
    used_.insert(full);
    auto it = config_.find(full);
    if (it == config_.end()) return fallback;
    if (it->second.kind != ConfigValue::Kind::kScalar) {
      fail(full + ": expected a word, got a list");
      return fallback;
    }
    return it->second.text;
  }

  std::vector<double> list(const std::string& key, std::size_t expected_size) {
    const std::string full = kPrefix + key;
    used_.insert(full);
    auto it = config_.find(full);
    if (it == config_.end()) {
      fail(full + ": missing (required)");
      return {};
    }
    if (it->second.kind != ConfigValue::Kind::kList || it->second.items.size() != expected_size) {
      fail(full + ": expected a list of " + std::to_string(expected_size) + " numbers");
      return {};
    }
    std::vector<double> values;
    for (const auto& item : it->second.items) values.push_back(parse(full, item));
    return values;
  }

  void markUsedPrefix(const std::string& prefix) {
    for (const auto& kv : config_)
      if (kv.first.compare(0, prefix.size(), prefix) == 0) used_.insert(kv.first);
  }

  void reportUnknown() {
    if (failed()) return;
    bool any_robot_key = false;
    for (const auto& kv : config_) {
      if (kv.first.compare(0, 6, kPrefix) != 0) {
        fail(kv.first + ": unknown key (robot parameters live under 'robot:')");
        return;
      }
      any_robot_key = true;
      if (!used_.count(kv.first)) {
        fail(kv.first + ": unknown key");
        return;
      }
    }
    if (!any_robot_key) fail("robot: missing (the file has no 'robot:' section)");
  }

  void fail(const std::string& message) {
    if (error_.empty()) error_ = message;
  }

 private:
  double parse(const std::string& key, const std::string& text) {
    errno = 0;
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end == text.c_str() || *end != '\0' || errno == ERANGE) {
      fail(key + ": expected a number, got '" + text + "'");
      return 0.0;
    }
    if (!std::isfinite(value)) fail(key + ": must be finite (got '" + text + "')");
    return value;
  }

  const FlatConfig& config_;
  std::set<std::string> used_;
  std::string error_;
  std::vector<std::string> notes_;
};

}  // namespace

RobotConfigResult parseRobotConfig(const FlatConfig& config) {
  RobotConfigResult result;
  Reader in(config);
  RobotParams& p = result.params;

  const double wheel_radius = in.number("wheel_radius");
  const double max_wheel_speed = in.number("max_wheel_speed");
  const std::string layout = in.text("layout", "kiwi");
  if (layout == "kiwi") {
    const double base_radius = in.number("base_radius");
    if (!in.failed() && !(base_radius > 0.0))
      in.fail("robot.base_radius: must be a finite number > 0 (got " + std::to_string(base_radius) + ")");
    const double default_first_angle = 90.0;
    const double first_angle = in.number("first_wheel_angle_deg", &default_first_angle);
    if (in.has("wheels")) in.fail("robot.wheels: not allowed with layout 'kiwi' (use layout: custom)");
    p.wheels = kiwiLayout(base_radius, first_angle, wheel_radius, max_wheel_speed);
  } else if (layout == "custom") {
    for (int i = 0; !in.failed(); ++i) {
      const std::string base = "wheels." + std::to_string(i) + ".";
      if (!in.has(base + "x") && !in.has(base + "y") && !in.has(base + "drive_angle_deg")) break;
      WheelParams w;
      w.contact_m = {in.number(base + "x"), in.number(base + "y")};
      const double angle = in.number(base + "drive_angle_deg") * M_PI / 180.0;
      w.drive_direction = {std::cos(angle), std::sin(angle)};
      w.radius_m = wheel_radius;
      w.max_rim_speed_mps = max_wheel_speed;
      p.wheels.push_back(w);
    }
    if (p.wheels.empty()) in.fail("robot.wheels: layout 'custom' needs a list of {x, y, drive_angle_deg}");
  } else {
    in.fail("robot.layout: must be 'kiwi' or 'custom' (got '" + layout + "')");
  }

  p.mass_kg = in.number("mass");
  p.inertia_z_kgm2 = in.number("inertia_z");
  const std::vector<double> cog = in.list("cog", 3);
  if (cog.size() == 3) p.cog_m = {cog[0], cog[1], cog[2]};
  p.friction_coefficient = in.number("friction_coefficient");
  const double default_safety = 0.58;  // thesis §5.5.4
  p.friction_safety = in.number("friction_safety", &default_safety);
  const double default_gravity = 9.81;
  p.gravity_mps2 = in.number("gravity", &default_gravity);
  p.motor.voltage_V = in.number("motor.voltage");
  p.motor.speed_constant_Vs_per_rad = in.number("motor.speed_constant");
  p.motor.armature_resistance_ohm = in.number("motor.armature_resistance");
  const double default_gear = 1.0, default_current_limit = 0.0;
  p.motor.gear_ratio = in.number("motor.gear_ratio", &default_gear);
  p.motor.current_limit_A = in.number("motor.current_limit", &default_current_limit);
  const double default_rated_torque = 0.0;
  p.motor.rated_torque_Nm = in.number("motor.rated_torque", &default_rated_torque);

  in.reportUnknown();
  result.notes = in.notes();
  if (in.failed()) {
    result.error = in.error();
    return result;
  }
  result.error = validate(p);
  return result;
}

std::string setNumericKey(FlatConfig& config, const std::string& key, double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  const std::string text = buffer;
  static const char* const kAxes[] = {"cog.x", "cog.y", "cog.z"};
  for (int axis = 0; axis < 3; ++axis) {
    if (key != kAxes[axis]) continue;
    auto it = config.find("robot.cog");
    if (it == config.end() || it->second.items.size() != 3) return "robot.cog: missing, cannot set " + key;
    it->second.items[axis] = text;
    return {};
  }
  auto it = config.find(kPrefix + key);
  if (it == config.end() || it->second.kind != ConfigValue::Kind::kScalar)
    return "--param " + key + ": not a numeric key of the robot (e.g. mass, cog.z, motor.voltage)";
  char* end = nullptr;
  std::strtod(it->second.text.c_str(), &end);
  if (end == it->second.text.c_str() || *end != '\0')
    return "--param " + key + ": the key's value is not a number";
  it->second.text = text;
  return {};
}

}  // namespace kiwi_controller

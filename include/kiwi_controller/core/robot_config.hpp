// Robot parameters from a flat key/value view of the robot YAML, shared by the YAML loader
// (kiwi_design) and the rosparam loader (the node), so both accept and reject the same keys.
#pragma once

#include "kiwi_controller/core/robot_params.hpp"

#include <map>
#include <string>
#include <vector>

namespace kiwi_controller {

/// One leaf of the configuration tree. Scalars keep their text; the parser decides the type.
struct ConfigValue {
  enum class Kind { kScalar, kList };
  Kind kind = Kind::kScalar;
  std::string text;                 ///< kScalar: the value as written
  std::vector<std::string> items;   ///< kList: each element as written
};

/// Keys are dotted paths from the document root: "robot.mass", "robot.motor.voltage",
/// "robot.cog" (a list), "robot.wheels.0.x" (lists of maps are indexed).
using FlatConfig = std::map<std::string, ConfigValue>;

struct RobotConfigResult {
  RobotParams params;
  std::string error;                ///< empty on success; else one line naming the key
  std::vector<std::string> notes;   ///< defaults that were applied, for the start-up log
  bool ok() const { return error.empty(); }
};

/// Parses and validates. Unknown keys under "robot." are errors (a typo must not
/// silently fall back to a default).
RobotConfigResult parseRobotConfig(const FlatConfig& config);

/// Sets one numeric robot key ("mass", "cog.z", "motor.voltage", …) in a flat config;
/// used by `kiwi_design sweep`. Returns an error line, or empty.
std::string setNumericKey(FlatConfig& config, const std::string& key, double value);

}  // namespace kiwi_controller

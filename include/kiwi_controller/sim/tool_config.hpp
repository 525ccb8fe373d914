// The simulator tools' start-up (kiwi_slip_test, kiwi_slip_route): a robot YAML and an
// optional simulator YAML → the model and the simulator's parameters. Header-only: the tools
// link kiwi_robot_yaml, the simulator's libraries do not.
#pragma once

#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"
#include "kiwi_controller/sim/sim_params.hpp"

#include <string>

namespace kiwi_controller {
namespace sim {

/// "" and `model`, `sim` filled, or the first problem's one line. `sim_path` empty: the
/// simulator's defaults.
inline std::string loadRobotAndSim(const std::string& robot_path, const std::string& sim_path, RobotModel& model,
                                   SimParams& sim) {
  FlatConfig robot_flat, sim_flat;
  std::string error = loadYamlFlatConfig(robot_path, robot_flat);
  if (error.empty() && !sim_path.empty()) error = loadYamlFlatConfig(sim_path, sim_flat);
  if (!error.empty()) return error;
  const RobotConfigResult robot = parseRobotConfig(robot_flat);
  if (!robot.ok()) return robot.error;
  const RobotModelResult built = buildRobotModel(robot.params);
  if (!built.ok()) return built.error;
  const SimParamsResult parsed = parseSimParams(sim_flat);
  if (!parsed.ok()) return parsed.error;
  model = built.model;
  sim = parsed.params;
  return "";
}

}  // namespace sim
}  // namespace kiwi_controller

// Shared by the simulator tests: the Ethon robot from config/ethon.yaml.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"

#include <gtest/gtest.h>

#include <string>

namespace kiwi_controller {
namespace sim_test {

inline RobotParams ethonParams() {
  FlatConfig flat;
  const std::string error = loadYamlFlatConfig(std::string(KIWI_SOURCE_DIR) + "/config/ethon.yaml", flat);
  EXPECT_EQ(error, "");
  const RobotConfigResult parsed = parseRobotConfig(flat);
  EXPECT_TRUE(parsed.ok()) << parsed.error;
  return parsed.params;
}

inline RobotModel buildModel(const RobotParams& params) {
  const RobotModelResult built = buildRobotModel(params);
  EXPECT_TRUE(built.ok()) << built.error;
  return built.model;
}

}  // namespace sim_test
}  // namespace kiwi_controller

// The Ethon robot of config/ethon.yaml, built as the node builds it (KIWI_SOURCE_DIR from CMake).
#pragma once

#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"

#include <gtest/gtest.h>

namespace kiwi_test {

inline kiwi_controller::RobotModel ethonModel() {
  using namespace kiwi_controller;
  FlatConfig flat;
  EXPECT_EQ(loadYamlFlatConfig(std::string(KIWI_SOURCE_DIR) + "/config/ethon.yaml", flat), "");
  const RobotConfigResult config = parseRobotConfig(flat);
  EXPECT_TRUE(config.ok()) << config.error;
  const RobotModelResult built = buildRobotModel(config.params);
  EXPECT_TRUE(built.ok()) << built.error;
  return built.model;
}

}  // namespace kiwi_test

// The Ethon robot for every test: config/ethon.yaml, parsed the way kiwi_design and the
// nodes parse it, so a test never carries its own copy of the robot's numbers.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"
#include "support/files.hpp"

#include <gtest/gtest.h>

#include <string>

namespace kiwi_test {

/// config/ethon.yaml's robot; `centred_cog` moves the CoG over the geometric centre
/// (same height), for tests of the symmetric robot.
inline kiwi_controller::RobotParams ethonParams(bool centred_cog = false) {
  kiwi_controller::FlatConfig flat;
  EXPECT_EQ(kiwi_controller::loadYamlFlatConfig(sourcePath("config/ethon.yaml"), flat), "");
  const kiwi_controller::RobotConfigResult parsed = kiwi_controller::parseRobotConfig(flat);
  EXPECT_TRUE(parsed.ok()) << parsed.error;
  kiwi_controller::RobotParams params = parsed.params;
  if (centred_cog) params.cog_m.head<2>().setZero();
  return params;
}

/// The model of `params`; a build error fails the test.
inline kiwi_controller::RobotModel buildOrDie(const kiwi_controller::RobotParams& params) {
  const kiwi_controller::RobotModelResult built = kiwi_controller::buildRobotModel(params);
  EXPECT_TRUE(built.ok()) << built.error;
  return built.model;
}

inline kiwi_controller::RobotModel ethonModel(bool centred_cog = false) {
  return buildOrDie(ethonParams(centred_cog));
}

}  // namespace kiwi_test

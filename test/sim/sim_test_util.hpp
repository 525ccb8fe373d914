// Shared by the simulator tests: the Ethon robot from config/ethon.yaml, wheel torques for a
// prescribed motion.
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

// Wheel torques that make the robot (sticking) accelerate at twist rate `rate` at `twist`:
// τ_i = r F_i + J_w (J_i · rate) / r with the core's F = D · a_cog, wheel spin included.
inline Eigen::Vector3d torquesFor(const RobotModel& model, double wheel_inertia, const Twist& twist,
                                  const Twist& rate) {
  Eigen::Vector3d drive, load;
  wheelForces(model, cogAcceleration(model, twist, rate), drive, load);
  WheelVector rim_accel(3);
  inverseKinematics(model, rate, rim_accel);
  Eigen::Vector3d torque;
  for (int i = 0; i < 3; ++i) {
    const double r = model.params.wheels[i].radius_m;
    torque(i) = r * drive(i) + wheel_inertia * rim_accel(i) / r;
  }
  return torque;
}

}  // namespace sim_test
}  // namespace kiwi_controller

// The Ethon robot (config/ethon.yaml) for the planner tests.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"

#include <gtest/gtest.h>

namespace kiwi_test {

inline kiwi_controller::RobotModel ethonModel() {
  using namespace kiwi_controller;
  RobotParams p;
  p.wheels = kiwiLayout(0.30, 90.0, 0.05, 1.0);
  p.mass_kg = 37.0;
  p.inertia_z_kgm2 = 20.0;
  p.cog_m = Eigen::Vector3d(-0.02, 0.02, 0.35);
  p.friction_coefficient = 0.26;
  p.friction_safety = 0.58;
  p.gravity_mps2 = 9.81;
  p.motor = MotorParams{24.0, 0.2, 1.5, 1.0, 6.0};
  RobotModelResult r = buildRobotModel(p);
  EXPECT_TRUE(r.ok()) << r.error;
  return r.model;
}

}  // namespace kiwi_test

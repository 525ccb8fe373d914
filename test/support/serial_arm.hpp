// A base with an n-link serial arm of revolute joints (axes alternating z, y), as a
// KinematicTree: shared by the mass-properties tests and the benchmark.
#pragma once

#include "kiwi_controller/core/mass_properties.hpp"

#include <string>

namespace kiwi_test {

/// A solid box of `mass_kg` with edges a (x), b (y), c (z): inertia about its centre.
inline Eigen::Matrix3d boxInertia(double mass_kg, double a, double b, double c) {
  return (mass_kg / 12.0 * Eigen::Vector3d(b * b + c * c, a * a + c * c, a * a + b * b)).asDiagonal();
}

/// base_link (30 kg, CoM 0.3 m up) and `n` links of 1 kg, 0.1 m long along x, each on a
/// revolute joint 0.1 m beyond the previous link's origin (the first at 0.6 m height).
inline kiwi_controller::KinematicTree serialArm(int n) {
  using namespace kiwi_controller;
  KinematicTree tree;
  TreeLink base;
  base.name = "base_link";
  base.inertial.mass_kg = 30.0;
  base.inertial.com_m = Eigen::Vector3d(0.0, 0.0, 0.3);
  base.inertial.inertia_about_com_kgm2 = boxInertia(30.0, 0.5, 0.5, 0.6);
  tree.links.push_back(base);
  for (int i = 0; i < n; ++i) {
    TreeLink l;
    l.name = "arm_" + std::to_string(i + 1);
    l.parent = i;
    l.joint_name = "arm_joint_" + std::to_string(i + 1);
    l.joint_type = JointType::kRevolute;
    l.joint_origin = Eigen::Isometry3d::Identity();
    l.joint_origin.translation() = i == 0 ? Eigen::Vector3d(0.0, 0.0, 0.6) : Eigen::Vector3d(0.1, 0.0, 0.0);
    l.axis = i % 2 == 0 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
    l.position_index = i;
    l.inertial.mass_kg = 1.0;
    l.inertial.com_m = Eigen::Vector3d(0.05, 0.0, 0.0);
    l.inertial.inertia_about_com_kgm2 = boxInertia(1.0, 0.1, 0.04, 0.04);
    tree.links.push_back(l);
    tree.joint_names.push_back(l.joint_name);
  }
  return tree;
}

}  // namespace kiwi_test

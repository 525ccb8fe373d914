// A URDF (urdfdom) → the core's KinematicTree (core/mass_properties.hpp), for the whole
// robot's mass properties as its joints move (docs/mass_properties.md).
//
//  - Every link of the URDF, from its root, in topological order; the result is expressed in
//    `base_link` (the root itself, or reached from the root through fixed joints only).
//  - fixed, revolute, continuous, prismatic joints as they are; a mimic joint follows its
//    source joint (position = multiplier q_source + offset) and takes no position of its own.
//  - floating and planar joints are refused: joint_states carries no pose for them (a body
//    that moves freely is a payload, PayloadSet).
//  - a link without <inertial> contributes nothing; an <inertial> is validated (mass >= 0,
//    a symmetric positive semi-definite inertia obeying the triangle inequality).
#pragma once

#include "kiwi_controller/core/mass_properties.hpp"

#include <string>

namespace kiwi_controller {

struct UrdfTreeResult {
  KinematicTree tree;
  std::string error;  ///< one line, or empty
  bool ok() const { return error.empty(); }
};

UrdfTreeResult kinematicTreeFromUrdf(const std::string& urdf_xml, const std::string& base_link = "base_link");

}  // namespace kiwi_controller

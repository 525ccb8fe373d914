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

#include <urdf_model/model.h>
#include <urdf_world/types.h>

#include <string>

namespace kiwi_controller {

/// urdfdom's parse with its console_bridge lines collected into one (console_bridge's handler
/// is process-global: one parse at a time). `model` is null when urdfdom refused the text;
/// `errors`: it logged an error, e.g. dropped an <inertial> it could not read, and may still
/// have returned a model.
struct UrdfParse {
  urdf::ModelInterfaceSharedPtr model;
  std::string messages;  ///< urdfdom's warnings and errors, "; "-joined, newlines flattened
  bool errors = false;
  /// The one-line refusal when `model` is null: "robot_description: not a valid URDF (urdfdom: …)".
  std::string refusal() const {
    return "robot_description: not a valid URDF (urdfdom: " + (messages.empty() ? std::string("could not parse it") : messages) + ")";
  }
};
UrdfParse parseUrdf(const std::string& urdf_xml);

/// parseUrdf(), and the link `base_link` of its model. On refusal `base` is null and `error`
/// one line: urdfdom refused the text; (refuse_dropped) it logged an error, e.g. dropped an
/// element it could not read; or the model has no such link.
struct UrdfBaseLink {
  urdf::ModelInterfaceSharedPtr model;
  urdf::LinkConstSharedPtr base;
  std::string error;
};
UrdfBaseLink parseUrdfBaseLink(const std::string& urdf_xml, const std::string& base_link, bool refuse_dropped);

struct UrdfTreeResult {
  KinematicTree tree;
  std::string error;  ///< one line, or empty
  bool ok() const { return error.empty(); }
};

UrdfTreeResult kinematicTreeFromUrdf(const std::string& urdf_xml, const std::string& base_link = "base_link");

}  // namespace kiwi_controller

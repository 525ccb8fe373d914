// Robot geometry and mass properties from a URDF (urdfdom), as robot-config keys.
//
// Convention (docs/node.md, config/ethon.urdf):
//  - base_link's <inertial> is the whole robot as one rigid body (thesis Assumption II):
//    mass → robot.mass, the inertia tensor rotated into base_link → its zz → robot.inertia_z
//    (about the vertical through the CoG), the inertial origin → robot.cog (x, y, h).
//  - each wheel joint (continuous, parent base_link) has its origin AT THE CONTACT POINT
//    on the floor: origin x, y → the contact point p_i; z must be 0.
//  - its axis (in the joint frame, rotated by the origin's rpy into base_link) is the
//    wheel's spin axis; the drive direction — where the contact point pushes the robot
//    for a positive joint velocity — is e_i = axis × ẑ, normalised in the floor plane.
//    (A wheel spinning +ω about a rolls its centre along ω r (a × ẑ).)
//  - the wheel radius, when the child link has a cylinder collision (or visual), is its
//    radius → robot.wheel_radius (all wheels must agree).
#pragma once

#include "kiwi_controller/core/robot_config.hpp"

#include <map>
#include <string>
#include <vector>

namespace kiwi_controller {

struct UrdfRobotKeys {
  FlatConfig keys;                           ///< "robot.layout" = custom, wheels.i.{x,y,drive_angle_deg}, …
  std::map<std::string, std::string> origin; ///< key → "robot_description: joint wheel_1_joint origin"
  std::string error;                         ///< one line, or empty
  bool ok() const { return error.empty(); }
};

UrdfRobotKeys robotKeysFromUrdf(const std::string& urdf_xml, const std::vector<std::string>& wheel_joints,
                                const std::string& base_link);

}  // namespace kiwi_controller

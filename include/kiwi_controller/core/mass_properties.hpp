// The whole robot's mass, CoG and inertia from its links and payloads: rigid bodies combined
// by the parallel-axis theorem (exact 3x3), a kinematic tree as plain data (links in
// topological order, joint transforms from a joint-position vector), and the result mapped
// onto RobotParams (mass_kg, cog_m, inertia_z_kgm2). Eigen only (docs/mass_properties.md).
#pragma once

#include "kiwi_controller/core/robot_params.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace kiwi_controller {

/// A rigid body in some frame F: mass, centre of mass in F, inertia about the CoM in F's axes.
struct RigidBody {
  double mass_kg = 0.0;
  Eigen::Vector3d com_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_about_com_kgm2 = Eigen::Matrix3d::Zero();
};

/// Empty when `body` is physical, otherwise one line "<where> <field>: ..." naming the first
/// bad field: mass finite and >= 0, CoM finite, inertia finite, symmetric, positive
/// semi-definite, principal moments obeying the triangle inequality, zero when the mass is.
std::string validateRigidBody(const RigidBody& body, const std::string& where);

/// `body` (given in frame F) expressed in frame G, with `F_in_G` the pose of F in G.
RigidBody transformBody(const RigidBody& body, const Eigen::Isometry3d& F_in_G);

/// a and b (same frame) as one body: masses add, the CoM is the mass-weighted mean, the
/// inertia about it is both inertias moved there by the parallel-axis theorem.
RigidBody combineBodies(const RigidBody& a, const RigidBody& b);

enum class JointType { kFixed, kRevolute, kContinuous, kPrismatic };

struct TreeLink {
  std::string name;
  int parent = -1;                 ///< index in KinematicTree::links, < this link's; -1 = the root
  std::string joint_name;          ///< joint from the parent ("" for the root)
  JointType joint_type = JointType::kFixed;
  Eigen::Isometry3d joint_origin = Eigen::Isometry3d::Identity();  ///< parent frame → joint frame at q = 0
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();                 ///< unit, in the joint frame
  int position_index = -1;         ///< into the joint-position vector; -1 for a fixed joint
  /// The joint's position is position_scale q[position_index] + position_offset (a mimic
  /// joint follows its source joint this way; 1, 0 for an ordinary joint).
  double position_scale = 1.0;
  double position_offset = 0.0;
  RigidBody inertial;              ///< in the link frame; mass 0 and no inertia = contributes nothing
};

struct KinematicTree {
  std::vector<TreeLink> links;     ///< topological order: a parent before its children; links[0] the root
  Eigen::Isometry3d root_in_base = Eigen::Isometry3d::Identity();  ///< root frame → base_link
  std::vector<std::string> joint_names;        ///< the joint-position vector, by index
  std::vector<std::string> mimic_joint_names;  ///< accepted in joint_states and ignored (they follow)
};

/// Empty when the tree is well formed and every inertial is physical, otherwise one line naming
/// the link and the field, e.g. "link arm <inertial> mass: must be a finite number >= 0 (got -1)".
std::string validate(const KinematicTree& tree);

/// Preallocated for one tree: computeMassProperties allocates nothing.
struct MassPropertiesWorkspace {
  MassPropertiesWorkspace() = default;
  explicit MassPropertiesWorkspace(const KinematicTree& tree) : link_in_root(tree.links.size()) {}
  std::vector<Eigen::Isometry3d> link_in_root;
};

/// The whole tree as one body in base_link, for joint positions `q` (size joint_names.size()).
/// False (and `out_in_base` untouched) when q has the wrong size, a position is not finite, or
/// the workspace was made for another tree's size.
bool computeMassProperties(const KinematicTree& tree, const std::vector<double>& q,
                           MassPropertiesWorkspace& workspace, RigidBody& out_in_base);

/// joint_states (names, positions) into `q` (size joint_names.size(); other entries are kept).
/// Empty, or one line: sizes differ, an unknown joint, a position that is not finite. Mimic
/// joints' names are accepted and ignored.
std::string applyJointStates(const KinematicTree& tree, const std::vector<std::string>& names,
                             const std::vector<double>& positions, std::vector<double>& q);

/// Payloads (geometry_msgs/InertiaStamped semantics) keyed by frame id: each a rigid body given
/// in its frame (CoM in the frame, inertia about the CoM in the frame's axes) attached at that
/// frame's pose in base_link. Setting a mass of 0 removes the payload.
class PayloadSet {
 public:
  static constexpr int kMaxPayloads = 16;
  /// Empty, or one line "payload <frame_id> <field>: ..." (the set is then unchanged).
  std::string set(const std::string& frame_id, const RigidBody& body_in_frame,
                  const Eigen::Isometry3d& frame_in_base);
  void clear() { count_ = 0; }
  int size() const { return count_; }
  /// `whole` with every payload added (in base_link). No allocation.
  RigidBody addTo(const RigidBody& whole) const;

 private:
  std::string frame_ids_[kMaxPayloads];
  RigidBody bodies_in_base_[kMaxPayloads];
  int count_ = 0;
};

/// `base` with mass_kg, cog_m (base_link: x, y from the geometric centre, z = height above the
/// floor) and inertia_z_kgm2 (zz of the inertia about the CoG: about its vertical) from `whole`.
RobotParams applyMassProperties(const RobotParams& base, const RigidBody& whole);

}  // namespace kiwi_controller

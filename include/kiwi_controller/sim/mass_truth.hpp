// The simulator's true mass distribution (docs/simulator.md, "Arm and payloads"): a kinematic
// tree (the URDF's, or one base_link body from the robot YAML), an arm that follows a
// joint trajectory, and payloads (geometry_msgs/InertiaStamped semantics) attached to the
// tree's links. The whole body goes into the plant (RigidBodyPlant::setMassProperties)
// between physics steps, recomputed only when a joint or a payload changed. Separate from
// the node's model: the node learns only from joint_states and its payload topic. ROS-free.
#pragma once

#include "kiwi_controller/core/mass_properties.hpp"
#include "kiwi_controller/core/robot_params.hpp"
#include "kiwi_controller/sim/plant.hpp"

#include <string>
#include <utility>
#include <vector>

namespace kiwi_controller {
namespace sim {

/// One waypoint of `~arm_trajectory`: the time after the simulation's start and the arm
/// joints' positions there [rad or m]. A joint not named keeps the previous waypoint's value
/// (the first waypoint's unnamed joints: 0, the URDF's zero).
struct ArmWaypoint {
  double t_s = 0.0;
  std::vector<std::pair<std::string, double>> positions;
};

/// Piecewise linear in time through the waypoints; before the first waypoint the arm holds
/// the first, after the last it holds the last.
class ArmTrajectory {
 public:
  bool empty() const { return times_s_.empty(); }
  double endS() const { return times_s_.empty() ? 0.0 : times_s_.back(); }
  /// Writes the arm joints' positions at t_s into q (the tree's position vector; the other
  /// entries are kept). No allocation.
  void sample(double t_s, std::vector<double>& q) const;
  /// The indices into the tree's position vector that the trajectory drives (the arm joints).
  const std::vector<int>& jointIndices() const { return joint_index_; }

 private:
  friend std::string buildArmTrajectory(const KinematicTree&, const std::vector<std::string>&,
                                        const std::vector<ArmWaypoint>&, ArmTrajectory&);
  std::vector<double> times_s_;
  std::vector<std::vector<double>> positions_;  ///< per waypoint, per arm joint
  std::vector<int> joint_index_;
};

/// The tree's moving joints minus `wheel_joints`, in the tree's order.
std::vector<std::string> armJointNames(const KinematicTree& tree, const std::vector<std::string>& wheel_joints);

/// Empty, or one line "arm_trajectory[k] ...": times finite, >= 0 and strictly increasing,
/// names arm joints (`arm_joints`, each a moving joint of the tree), positions finite; at least
/// one waypoint. `out` drives every arm joint (in arm_joints' order).
std::string buildArmTrajectory(const KinematicTree& tree, const std::vector<std::string>& arm_joints,
                               const std::vector<ArmWaypoint>& waypoints, ArmTrajectory& out);

/// A one-link tree "base_link" carrying the robot YAML's body: mass_kg at cog_m, I_z as
/// given (Ixx = Iyy = I_z / 2: the plant uses I_z only).
KinematicTree singleBodyTree(const RobotParams& params);

class MassTruth {
 public:
  static constexpr int kMaxPayloads = PayloadSet::kMaxPayloads;

  /// `tree` must be valid (validate(tree) empty); the joints start at 0.
  explicit MassTruth(const KinematicTree& tree);

  const KinematicTree& tree() const { return tree_; }
  const std::vector<double>& jointPositions() const { return q_; }
  /// Sets the whole position vector (size tree().joint_names.size()); a change is recomputed
  /// at the next update(). No allocation. False on a wrong size or a non-finite entry.
  bool setJointPositions(const std::vector<double>& q);
  /// The arm at t_s of `trajectory`. No allocation.
  void followTrajectory(const ArmTrajectory& trajectory, double t_s);

  /// A payload in `frame_id` (base_link or a link of the tree): mass, CoM in the frame,
  /// inertia about the CoM in the frame's axes; it moves with its link. One per frame id
  /// (a new one replaces it), mass 0 removes. Empty, or one line "payload <frame_id> ...".
  std::string setPayload(const std::string& frame_id, const RigidBody& body_in_frame);
  int payloadCount() const { return payload_count_; }

  /// Recomputes the whole body in base_link when a joint or a payload changed since the
  /// last update; true when it did. No allocation.
  bool update();
  const RigidBody& whole() const { return whole_; }
  /// `base` with the whole body's mass, cog_m and inertia_z_kgm2.
  RobotParams robotParams(const RobotParams& base) const { return applyMassProperties(base, whole_); }
  /// update(), then the plant's mass properties when they differ from whole(); empty or the
  /// plant's reason. No allocation when valid.
  std::string updatePlant(RigidBodyPlant& plant);

 private:
  KinematicTree tree_;
  MassPropertiesWorkspace workspace_;
  std::vector<double> q_;
  std::vector<double> scratch_q_;
  RigidBody whole_;
  bool dirty_ = true;
  std::string payload_frame_[kMaxPayloads];
  int payload_link_[kMaxPayloads] = {};
  RigidBody payload_body_[kMaxPayloads];
  int payload_count_ = 0;
};

}  // namespace sim
}  // namespace kiwi_controller

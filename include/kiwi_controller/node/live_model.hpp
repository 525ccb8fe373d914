// Live mass properties for the node, ROS-free (docs/node.md "Live mass properties"):
//  - LiveMassModel: the URDF tree, the joint positions and the payloads → the RobotModel the
//    limiter should use, plus whether its CoG lies inside the support polygon. Runs in a ROS
//    callback thread (allocates: buildRobotModel), never in the control loop.
//  - ModelHandoff: a triple buffer of such models between that one writer and the loop; the
//    loop takes the newest between two cycles without locking or allocating.
//  - applyModelHandoff: the loop's side of the switch (DriveCycle calls it before a cycle).
#pragma once

#include "kiwi_controller/core/mass_properties.hpp"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/master/drive_controller.hpp"

#include <Eigen/Geometry>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace node {

/// Signed distance [m] of `p` from the boundary of the wheel contacts' convex hull (the
/// support polygon): > 0 inside, 0 on an edge, < 0 outside. Needs >= 3 contacts not on a line.
double supportMargin_m(const std::vector<WheelParams>& wheels, const Eigen::Vector2d& p);

/// The CoG is supported only strictly inside the polygon (as validate(RobotParams) requires).
inline bool cogSupported(double margin_m) { return margin_m > 0.0; }

/// A geometry_msgs/InertiaStamped's numbers, checked field by field: empty, or
/// "inertia.m: must be a finite number >= 0 (got nan)" / "inertia.com: must be finite" /
/// "inertia.ixy: must be finite (got inf)", then validateRigidBody's physical checks
/// ("inertia: must be positive semi-definite ..."). On success `out` is the body in its frame.
std::string payloadFromFields(double m, const Eigen::Vector3d& com, double ixx, double ixy, double ixz, double iyy,
                              double iyz, double izz, RigidBody& out);

/// One model for the loop: the RobotModel to use, and what it came from.
struct LiveModel {
  RobotModel model;          ///< the last model whose CoG was supported (the one to brake with otherwise)
  RigidBody whole;           ///< the robot + payloads now, in base_link
  double support_margin_m = 0.0;
  bool supported = true;     ///< whole's CoG strictly inside the support polygon
  std::uint64_t version = 0; ///< 1, 2, ... per publish
};

/// Single writer (the callback thread), single reader (the loop). Lock-free, no allocation
/// on either side after construction.
class ModelHandoff {
 public:
  /// The writer's slot: fill it, then publish(). Never read by the loop meanwhile.
  LiveModel& back() { return slots_[back_]; }
  /// Hands back() to the loop, numbered (LiveModel::version = 1, 2, ...).
  void publish();
  /// The loop's side: the newest published slot when one arrived since the last call, else
  /// nullptr. The returned slot stays valid (untouched by the writer) until the next take().
  const LiveModel* take();

 private:
  static constexpr unsigned kFresh = 4u;
  std::array<LiveModel, 3> slots_;
  std::atomic<unsigned> middle_{1};  ///< index | kFresh
  unsigned back_ = 0;                ///< writer's
  unsigned front_ = 2;               ///< reader's
  std::uint64_t published_ = 0;      ///< writer's
};

/// The loop's side of a switch, between two cycles: when `handoff` has a newer model, the
/// controller uses it from this cycle on (never inside one) and the support stop follows
/// its `supported`. Returns the model now in use's slot, or nullptr if nothing changed.
const LiveModel* applyModelHandoff(ModelHandoff& handoff, master::DriveController& controller, double now_s);

/// Resolves a frame id's pose in base_link (tf in the node); false with a reason.
using FrameResolver = std::function<bool(const std::string& frame_id, Eigen::Isometry3d& frame_in_base, std::string& why)>;

/// The robot's mass properties from the tree, the joints and the payloads.
class LiveMassModel {
 public:
  /// `base`: the start-up RobotParams (wheels, friction, motor); `tree` from the URDF. When
  /// the tree carries no mass (no <inertial>), base's mass, CoG and I_z are the robot body.
  LiveMassModel(const RobotParams& base, KinematicTree tree);

  /// joint_states: names not in the tree are ignored (other joints exist), a non-finite
  /// position of a tree joint refuses the whole message ("joint_states: joint elbow_joint
  /// position: must be finite (got nan)"). True in `changed` when a position moved.
  std::string applyJointStates(const std::vector<std::string>& names, const std::vector<double>& positions,
                               bool& changed);

  /// A payload in `frame_id` (mass 0 removes it); the frame is resolved now and at every
  /// compute(). Refused: an empty frame, a frame `resolve` fails for, a non-physical body,
  /// more than PayloadSet::kMaxPayloads. The set is unchanged then.
  std::string setPayload(const std::string& frame_id, const RigidBody& body_in_frame, const FrameResolver& resolve);

  /// The whole robot now (frames re-resolved; one that fails keeps its last pose).
  RigidBody whole(const FrameResolver& resolve);

  /// Fills `out` (a ModelHandoff slot): the model of `whole`, or — when its CoG is outside
  /// the support polygon or the model does not build — the last good model with
  /// supported = false. Returns "" or why the model was not built.
  std::string fill(const RigidBody& whole, LiveModel& out);

  int payloadCount() const { return static_cast<int>(payloads_.size()); }
  const RobotParams& base() const { return base_; }
  const KinematicTree& tree() const { return tree_; }

 private:
  struct Payload {
    RigidBody body_in_frame;
    Eigen::Isometry3d frame_in_base = Eigen::Isometry3d::Identity();
  };
  RobotParams base_;
  KinematicTree tree_;
  bool tree_has_mass_ = false;
  RigidBody base_body_;  ///< without a massive tree: base's mass, CoG, I_z
  std::vector<double> q_;
  MassPropertiesWorkspace workspace_;
  std::map<std::string, Payload> payloads_;
  RobotModel last_good_;
  bool have_good_ = false;
};

}  // namespace node
}  // namespace kiwi_controller

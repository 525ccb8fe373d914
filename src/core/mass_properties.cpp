#include "kiwi_controller/core/mass_properties.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace kiwi_controller {

namespace {

// m (|d|² E − d dᵀ): the inertia of a point mass m at d about the origin (parallel-axis term).
Eigen::Matrix3d parallelAxis(double mass_kg, const Eigen::Vector3d& d) {
  return mass_kg * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
}

bool isEmpty(const RigidBody& body) {
  return body.mass_kg == 0.0 && body.inertia_about_com_kgm2.isZero(0.0);
}

Eigen::Isometry3d jointMotion(const TreeLink& link, double q) {
  switch (link.joint_type) {
    case JointType::kRevolute:
    case JointType::kContinuous:
      return Eigen::Isometry3d(Eigen::AngleAxisd(q, link.axis));
    case JointType::kPrismatic: {
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      t.translation() = q * link.axis;
      return t;
    }
    case JointType::kFixed:
      break;
  }
  return Eigen::Isometry3d::Identity();
}

}  // namespace

std::string validateRigidBody(const RigidBody& body, const std::string& where) {
  if (!std::isfinite(body.mass_kg) || body.mass_kg < 0.0)
    return where + " mass: must be a finite number >= 0" + gotValue(body.mass_kg);
  if (!body.com_m.allFinite()) return where + " origin: the centre of mass must be finite";
  const Eigen::Matrix3d& I = body.inertia_about_com_kgm2;
  if (!I.allFinite()) return where + " inertia: must be finite";
  const double scale = I.cwiseAbs().maxCoeff();
  if (body.mass_kg == 0.0 && scale > 0.0) return where + " inertia: must be zero with mass 0";
  const double tolerance = 1e-9 * scale;
  if ((I - I.transpose()).cwiseAbs().maxCoeff() > tolerance) return where + " inertia: must be symmetric";
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(0.5 * (I + I.transpose()), Eigen::EigenvaluesOnly);
  const Eigen::Vector3d p = solver.eigenvalues();  // ascending
  if (p(0) < -tolerance)
    return where + " inertia: must be positive semi-definite (smallest principal moment " + formatNumber(p(0)) + ")";
  if (p(2) > p(0) + p(1) + tolerance)
    return where + " inertia: principal moments " + formatNumber(p(0)) + ", " + formatNumber(p(1)) + ", " +
           formatNumber(p(2)) + " violate the triangle inequality (" + formatNumber(p(2)) + " > " +
           formatNumber(p(0)) + " + " + formatNumber(p(1)) + ")";
  return {};
}

RigidBody transformBody(const RigidBody& body, const Eigen::Isometry3d& F_in_G) {
  RigidBody out;
  out.mass_kg = body.mass_kg;
  out.com_m = F_in_G * body.com_m;
  const Eigen::Matrix3d R = F_in_G.linear();
  out.inertia_about_com_kgm2 = R * body.inertia_about_com_kgm2 * R.transpose();
  return out;
}

RigidBody combineBodies(const RigidBody& a, const RigidBody& b) {
  RigidBody out;
  out.mass_kg = a.mass_kg + b.mass_kg;
  // A massless side leaves the other's CoM exactly as it is.
  if (a.mass_kg == 0.0) out.com_m = b.com_m;
  else if (b.mass_kg == 0.0) out.com_m = a.com_m;
  else out.com_m = (a.mass_kg * a.com_m + b.mass_kg * b.com_m) / out.mass_kg;
  out.inertia_about_com_kgm2 = a.inertia_about_com_kgm2 + b.inertia_about_com_kgm2;
  if (a.mass_kg != 0.0) out.inertia_about_com_kgm2 += parallelAxis(a.mass_kg, a.com_m - out.com_m);
  if (b.mass_kg != 0.0) out.inertia_about_com_kgm2 += parallelAxis(b.mass_kg, b.com_m - out.com_m);
  return out;
}

std::string validate(const KinematicTree& tree) {
  if (tree.links.empty()) return "tree: no links";
  if (!tree.root_in_base.matrix().allFinite()) return "tree: the root's pose in base_link must be finite";
  const int joints = static_cast<int>(tree.joint_names.size());
  for (int i = 0; i < static_cast<int>(tree.links.size()); ++i) {
    const TreeLink& link = tree.links[i];
    const std::string where = "link " + link.name;
    if (i == 0 && link.parent != -1) return where + ": the root (first link) must have parent -1";
    if (i > 0 && (link.parent < 0 || link.parent >= i))
      return where + ": parent index " + std::to_string(link.parent) + " must name an earlier link";
    const std::string joint = "joint " + (link.joint_name.empty() ? link.name : link.joint_name);
    if (!link.joint_origin.matrix().allFinite()) return joint + " origin: must be finite";
    if (i > 0 && link.joint_type != JointType::kFixed) {
      if (link.position_index < 0 || link.position_index >= joints)
        return joint + ": position index " + std::to_string(link.position_index) + " outside 0.." +
               std::to_string(joints - 1);
      if (!link.axis.allFinite() || std::abs(link.axis.norm() - 1.0) > 1e-9)
        return joint + " axis: must be a unit vector";
      if (!std::isfinite(link.position_scale) || !std::isfinite(link.position_offset))
        return joint + " mimic: multiplier and offset must be finite";
    }
    const std::string bad = validateRigidBody(link.inertial, where + " <inertial>");
    if (!bad.empty()) return bad;
  }
  return {};
}

bool computeMassProperties(const KinematicTree& tree, const std::vector<double>& q,
                           MassPropertiesWorkspace& workspace, RigidBody& out_in_base) {
  const std::size_t n = tree.links.size();
  if (q.size() != tree.joint_names.size() || workspace.link_in_root.size() != n) return false;
  for (double v : q)
    if (!std::isfinite(v)) return false;
  RigidBody whole;
  for (std::size_t i = 0; i < n; ++i) {
    const TreeLink& link = tree.links[i];
    Eigen::Isometry3d& pose = workspace.link_in_root[i];
    if (link.parent < 0) {
      pose.setIdentity();
    } else {
      pose = workspace.link_in_root[link.parent] * link.joint_origin;
      if (link.joint_type != JointType::kFixed)
        pose = pose * jointMotion(link, link.position_scale * q[link.position_index] + link.position_offset);
    }
    if (!isEmpty(link.inertial)) whole = combineBodies(whole, transformBody(link.inertial, pose));
  }
  out_in_base = transformBody(whole, tree.root_in_base);
  return true;
}

std::string applyJointStates(const KinematicTree& tree, const std::vector<std::string>& names,
                             const std::vector<double>& positions, std::vector<double>& q) {
  if (names.size() != positions.size())
    return "joint_states: " + std::to_string(names.size()) + " names but " + std::to_string(positions.size()) +
           " positions";
  if (q.size() != tree.joint_names.size())
    return "joint_states: the position vector has " + std::to_string(q.size()) + " entries, the tree " +
           std::to_string(tree.joint_names.size()) + " joints";
  const auto& known = tree.joint_names;
  const auto& mimic = tree.mimic_joint_names;
  // Check everything first: a refused message changes nothing.
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (std::find(known.begin(), known.end(), names[k]) != known.end()) {
      if (!std::isfinite(positions[k]))
        return "joint_states: joint " + names[k] + " position: must be finite" + gotValue(positions[k]);
    } else if (std::find(mimic.begin(), mimic.end(), names[k]) == mimic.end()) {
      return "joint_states: unknown joint '" + names[k] + "' (not a moving joint of the robot's tree)";
    }
  }
  for (std::size_t k = 0; k < names.size(); ++k) {
    const auto it = std::find(known.begin(), known.end(), names[k]);
    if (it != known.end()) q[it - known.begin()] = positions[k];
  }
  return {};
}

std::string PayloadSet::set(const std::string& frame_id, const RigidBody& body_in_frame,
                            const Eigen::Isometry3d& frame_in_base) {
  if (frame_id.empty()) return "payload: frame_id must not be empty";
  int found = -1;
  for (int i = 0; i < count_; ++i)
    if (frame_ids_[i] == frame_id) found = i;
  const std::string where = "payload " + frame_id;
  if (body_in_frame.mass_kg == 0.0) {  // InertiaStamped with m = 0: remove
    if (found >= 0) {
      for (int i = found; i + 1 < count_; ++i) {
        frame_ids_[i] = frame_ids_[i + 1];
        bodies_in_base_[i] = bodies_in_base_[i + 1];
      }
      --count_;
    }
    return {};
  }
  const std::string bad = validateRigidBody(body_in_frame, where);
  if (!bad.empty()) return bad;
  if (!frame_in_base.matrix().allFinite()) return where + " pose: must be finite";
  if (found < 0) {
    if (count_ == kMaxPayloads) return where + ": at most " + std::to_string(kMaxPayloads) + " payloads";
    found = count_++;
    frame_ids_[found] = frame_id;
  }
  bodies_in_base_[found] = transformBody(body_in_frame, frame_in_base);
  return {};
}

RigidBody PayloadSet::addTo(const RigidBody& whole) const {
  RigidBody out = whole;
  for (int i = 0; i < count_; ++i) out = combineBodies(out, bodies_in_base_[i]);
  return out;
}

RobotParams applyMassProperties(const RobotParams& base, const RigidBody& whole) {
  RobotParams out = base;
  out.mass_kg = whole.mass_kg;
  out.cog_m = whole.com_m;
  out.inertia_z_kgm2 = whole.inertia_about_com_kgm2(2, 2);
  return out;
}

}  // namespace kiwi_controller

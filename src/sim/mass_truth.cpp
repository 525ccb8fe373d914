#include "kiwi_controller/sim/mass_truth.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kiwi_controller {
namespace sim {
namespace {

int indexOf(const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

std::vector<std::string> armJointNames(const KinematicTree& tree, const std::vector<std::string>& wheel_joints) {
  std::vector<std::string> out;
  for (const std::string& name : tree.joint_names)
    if (indexOf(wheel_joints, name) < 0) out.push_back(name);
  return out;
}

std::string buildArmTrajectory(const KinematicTree& tree, const std::vector<std::string>& arm_joints,
                               const std::vector<ArmWaypoint>& waypoints, ArmTrajectory& out) {
  if (waypoints.empty()) return "arm_trajectory: needs at least one waypoint";
  ArmTrajectory t;
  for (const std::string& name : arm_joints) {
    const int index = indexOf(tree.joint_names, name);
    if (index < 0) return "arm_trajectory: '" + name + "' is not a moving joint of robot_description";
    t.joint_index_.push_back(index);
  }
  std::vector<double> current(arm_joints.size(), 0.0);
  for (std::size_t k = 0; k < waypoints.size(); ++k) {
    const ArmWaypoint& w = waypoints[k];
    const std::string where = "arm_trajectory[" + std::to_string(k) + "]";
    if (!std::isfinite(w.t_s) || w.t_s < 0.0) return where + " t: must be a finite number >= 0 (got " + number(w.t_s) + ")";
    if (k > 0 && !(w.t_s > waypoints[k - 1].t_s))
      return where + " t: must be greater than the previous waypoint's (" + number(waypoints[k - 1].t_s) + ", got " +
             number(w.t_s) + ")";
    for (const auto& p : w.positions) {
      const int j = indexOf(arm_joints, p.first);
      if (j < 0) {
        if (indexOf(tree.joint_names, p.first) >= 0)
          return where + " positions: '" + p.first + "' is a wheel joint, not an arm joint";
        if (indexOf(tree.mimic_joint_names, p.first) >= 0)
          return where + " positions: '" + p.first + "' is a mimic joint (it follows its source)";
        return where + " positions: unknown joint '" + p.first + "' (not a moving joint of robot_description)";
      }
      if (!std::isfinite(p.second)) return where + " positions " + p.first + ": must be finite (got " + number(p.second) + ")";
      current[j] = p.second;
    }
    t.times_s_.push_back(w.t_s);
    t.positions_.push_back(current);
  }
  out = std::move(t);
  return {};
}

void ArmTrajectory::sample(double t_s, std::vector<double>& q) const {
  if (times_s_.empty()) return;
  const std::size_t n = joint_index_.size();
  // First waypoint later than t.
  const auto next = std::upper_bound(times_s_.begin(), times_s_.end(), t_s);
  if (next == times_s_.begin() || next == times_s_.end()) {
    const std::vector<double>& hold = next == times_s_.begin() ? positions_.front() : positions_.back();
    for (std::size_t j = 0; j < n; ++j) q[joint_index_[j]] = hold[j];
    return;
  }
  const std::size_t k = static_cast<std::size_t>(next - times_s_.begin());
  const double s = (t_s - times_s_[k - 1]) / (times_s_[k] - times_s_[k - 1]);
  for (std::size_t j = 0; j < n; ++j)
    q[joint_index_[j]] = positions_[k - 1][j] + s * (positions_[k][j] - positions_[k - 1][j]);
}

KinematicTree singleBodyTree(const RobotParams& params) {
  KinematicTree tree;
  TreeLink base;
  base.name = "base_link";
  base.inertial.mass_kg = params.mass_kg;
  base.inertial.com_m = params.cog_m;
  base.inertial.inertia_about_com_kgm2 =
      Eigen::Vector3d(0.5 * params.inertia_z_kgm2, 0.5 * params.inertia_z_kgm2, params.inertia_z_kgm2).asDiagonal();
  tree.links.push_back(base);
  return tree;
}

MassTruth::MassTruth(const KinematicTree& tree)
    : tree_(tree), workspace_(tree), q_(tree.joint_names.size(), 0.0), scratch_q_(q_) {
  update();
}

bool MassTruth::setJointPositions(const std::vector<double>& q) {
  if (q.size() != q_.size()) return false;
  for (double v : q)
    if (!std::isfinite(v)) return false;
  for (std::size_t i = 0; i < q.size(); ++i) {
    if (q[i] != q_[i]) {
      q_[i] = q[i];
      dirty_ = true;
    }
  }
  return true;
}

void MassTruth::followTrajectory(const ArmTrajectory& trajectory, double t_s) {
  scratch_q_ = q_;  // same size: no allocation
  trajectory.sample(t_s, scratch_q_);
  setJointPositions(scratch_q_);
}

std::string MassTruth::setPayload(const std::string& frame_id, const RigidBody& body_in_frame) {
  if (frame_id.empty()) return "payload: frame_id must not be empty";
  const std::string where = "payload " + frame_id;
  int link = -1;
  for (std::size_t i = 0; i < tree_.links.size(); ++i)
    if (tree_.links[i].name == frame_id) link = static_cast<int>(i);
  if (link < 0) return where + ": unknown frame (base_link or a link of robot_description)";
  const std::string bad = validateRigidBody(body_in_frame, where);
  if (!bad.empty()) return bad;
  int found = -1;
  for (int k = 0; k < payload_count_; ++k)
    if (payload_frame_[k] == frame_id) found = k;
  if (body_in_frame.mass_kg == 0.0) {
    if (found >= 0) {
      for (int k = found; k + 1 < payload_count_; ++k) {
        payload_frame_[k] = payload_frame_[k + 1];
        payload_link_[k] = payload_link_[k + 1];
        payload_body_[k] = payload_body_[k + 1];
      }
      --payload_count_;
      dirty_ = true;
    }
    return {};
  }
  if (found < 0) {
    if (payload_count_ == kMaxPayloads) return where + ": at most " + std::to_string(kMaxPayloads) + " payloads";
    found = payload_count_++;
    payload_frame_[found] = frame_id;
  }
  payload_link_[found] = link;
  payload_body_[found] = body_in_frame;
  dirty_ = true;
  return {};
}

bool MassTruth::update() {
  if (!dirty_) return false;
  dirty_ = false;
  RigidBody whole;
  if (!computeMassProperties(tree_, q_, workspace_, whole)) return false;
  for (int k = 0; k < payload_count_; ++k) {
    const Eigen::Isometry3d pose = tree_.root_in_base * workspace_.link_in_root[payload_link_[k]];
    whole = combineBodies(whole, transformBody(payload_body_[k], pose));
  }
  whole_ = whole;
  return true;
}

std::string MassTruth::updatePlant(RigidBodyPlant& plant) {
  update();
  const RobotParams& p = plant.model().params;
  if (p.mass_kg == whole_.mass_kg && p.cog_m == whole_.com_m && p.inertia_z_kgm2 == whole_.inertia_about_com_kgm2(2, 2))
    return {};
  return plant.setMassProperties(whole_.mass_kg, whole_.com_m, whole_.inertia_about_com_kgm2(2, 2));
}

}  // namespace sim
}  // namespace kiwi_controller

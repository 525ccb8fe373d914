#include "kiwi_controller/urdf_model/urdf_tree.hpp"

#include <urdf_parser/urdf_parser.h>

#include <console_bridge/console.h>

#include <cmath>
#include <map>
#include <mutex>

namespace kiwi_controller {

namespace {

Eigen::Isometry3d isometry(const urdf::Pose& pose) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return t;
}

// The link's <inertial> in the link frame: CoM at the inertial origin, the tensor (given in
// the origin's rotated axes) rotated into the link frame.
RigidBody inertialOf(const urdf::Inertial& in) {
  RigidBody body;
  body.mass_kg = in.mass;
  Eigen::Matrix3d I;
  I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  const Eigen::Isometry3d origin = isometry(in.origin);
  body.com_m = origin.translation();
  body.inertia_about_com_kgm2 = origin.linear() * I * origin.linear().transpose();
  return body;
}

bool isMoving(int type) {
  return type == urdf::Joint::REVOLUTE || type == urdf::Joint::CONTINUOUS || type == urdf::Joint::PRISMATIC;
}

}  // namespace

UrdfParse parseUrdf(const std::string& urdf_xml) {
  // Joins urdfdom's error and warning messages into one line.
  class Messages : public console_bridge::OutputHandler {
   public:
    void log(const std::string& message, console_bridge::LogLevel level, const char*, int) override {
      if (level < console_bridge::CONSOLE_BRIDGE_LOG_WARN) return;
      std::string flat = message;
      for (char& c : flat)
        if (c == '\n' || c == '\r') c = ' ';
      text += (text.empty() ? "" : "; ") + flat;
      if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) errors = true;
    }
    std::string text;
    bool errors = false;
  };
  static std::mutex parse_mutex;
  Messages messages;
  UrdfParse out;
  {
    std::lock_guard<std::mutex> lock(parse_mutex);
    console_bridge::useOutputHandler(&messages);
    out.model = urdf::parseURDF(urdf_xml);
    console_bridge::restorePreviousOutputHandler();
  }
  out.messages = messages.text;
  out.errors = messages.errors;
  return out;
}

UrdfBaseLink parseUrdfBaseLink(const std::string& urdf_xml, const std::string& base_link, bool refuse_dropped) {
  UrdfBaseLink out;
  const UrdfParse parsed = parseUrdf(urdf_xml);
  if (!parsed.model) {
    out.error = parsed.refusal();
    return out;
  }
  // E.g. a mass urdfdom cannot read: it drops that <inertial> and returns the model anyway.
  if (refuse_dropped && parsed.errors) {
    out.error = "robot_description: urdfdom dropped an element it could not parse (" + parsed.messages + ")";
    return out;
  }
  out.base = parsed.model->getLink(base_link);
  if (!out.base) {
    out.error = "robot_description: no link '" + base_link + "'";
    return out;
  }
  out.model = parsed.model;
  return out;
}

UrdfTreeResult kinematicTreeFromUrdf(const std::string& urdf_xml, const std::string& base_link) {
  UrdfTreeResult out;
  const UrdfBaseLink parsed = parseUrdfBaseLink(urdf_xml, base_link, true);
  if (!parsed.base) {
    out.error = parsed.error;
    return out;
  }
  // base_link in the root's frame: fixed joints only, so the result's frame does not move.
  Eigen::Isometry3d base_in_root = Eigen::Isometry3d::Identity();
  for (urdf::LinkConstSharedPtr l = parsed.base; l->parent_joint; l = l->getParent()) {
    const urdf::Joint& j = *l->parent_joint;
    if (j.type != urdf::Joint::FIXED) {
      out.error = "robot_description: joint " + j.name + ": between the root and " + base_link +
                  " only fixed joints are supported (base_link must not move in the tree)";
      return out;
    }
    base_in_root = isometry(j.parent_to_joint_origin_transform) * base_in_root;
  }
  KinematicTree& tree = out.tree;
  tree.root_in_base = base_in_root.inverse();

  // Topological order: breadth first from the root; moving joints numbered in that order.
  std::vector<urdf::LinkConstSharedPtr> order{parsed.model->getRoot()};
  std::map<std::string, int> index_of_link;
  for (std::size_t k = 0; k < order.size(); ++k) {
    index_of_link[order[k]->name] = static_cast<int>(k);
    for (const urdf::LinkSharedPtr& child : order[k]->child_links) order.push_back(child);
  }
  std::map<std::string, int> position_of_joint;
  for (const auto& link : order) {
    const urdf::JointConstSharedPtr j = link->parent_joint;
    if (!j) continue;
    const std::string where = "robot_description: joint " + j->name;
    if (j->type == urdf::Joint::FLOATING || j->type == urdf::Joint::PLANAR) {
      out.error = where + ": " + (j->type == urdf::Joint::FLOATING ? "floating" : "planar") +
                  " joints are not supported (joint_states gives no pose for them; attach a free body as a payload)";
      return out;
    }
    if (!isMoving(j->type) && j->type != urdf::Joint::FIXED) {
      out.error = where + ": unknown joint type";
      return out;
    }
    if (isMoving(j->type) && !j->mimic) {
      position_of_joint[j->name] = static_cast<int>(tree.joint_names.size());
      tree.joint_names.push_back(j->name);
    }
  }

  for (const auto& link : order) {
    TreeLink t;
    t.name = link->name;
    if (link->inertial) t.inertial = inertialOf(*link->inertial);
    const urdf::JointConstSharedPtr j = link->parent_joint;
    if (j) {
      const std::string where = "robot_description: joint " + j->name;
      t.parent = index_of_link.at(j->parent_link_name);
      t.joint_name = j->name;
      t.joint_origin = isometry(j->parent_to_joint_origin_transform);
      switch (j->type) {
        case urdf::Joint::REVOLUTE: t.joint_type = JointType::kRevolute; break;
        case urdf::Joint::CONTINUOUS: t.joint_type = JointType::kContinuous; break;
        case urdf::Joint::PRISMATIC: t.joint_type = JointType::kPrismatic; break;
        default: t.joint_type = JointType::kFixed; break;
      }
      if (isMoving(j->type)) {
        const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
        if (!axis.allFinite() || axis.norm() < 1e-12) {
          out.error = where + " axis: must be a finite, nonzero vector";
          return out;
        }
        t.axis = axis.normalized();
        // A mimic joint: follow the chain to a joint with a position of its own.
        urdf::JointConstSharedPtr source = j;
        double scale = 1.0, offset = 0.0;
        for (std::size_t hops = 0; source->mimic; ++hops) {
          const urdf::JointMimic& m = *source->mimic;
          const urdf::JointConstSharedPtr next = parsed.model->getJoint(m.joint_name);
          if (!next || !isMoving(next->type) || hops > order.size()) {
            out.error = where + " mimic: joint '" + m.joint_name + "' is not a moving joint (or the mimic chain loops)";
            return out;
          }
          offset += scale * m.offset;
          scale *= m.multiplier;
          source = next;
        }
        t.position_index = position_of_joint.at(source->name);
        t.position_scale = scale;
        t.position_offset = offset;
        if (j->mimic) tree.mimic_joint_names.push_back(j->name);
      }
    }
    tree.links.push_back(t);
  }
  const std::string bad = validate(tree);
  if (!bad.empty()) out.error = "robot_description: " + bad;
  return out;
}

}  // namespace kiwi_controller

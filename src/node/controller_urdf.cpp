#include "kiwi_controller/node/controller_urdf.hpp"
#include "kiwi_controller/common/format_number.hpp"
#include "kiwi_controller/urdf_model/urdf_tree.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>

namespace kiwi_controller {

namespace {

void setScalar(UrdfRobotKeys& out, const std::string& key, double value, const std::string& where) {
  ConfigValue c;
  c.text = formatNumber(value, 17);
  out.keys[key] = c;
  out.origin[key] = where;
}

Eigen::Matrix3d rotation(const urdf::Rotation& r) {
  return Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
}

}  // namespace

UrdfRobotKeys robotKeysFromUrdf(const std::string& urdf_xml, const std::vector<std::string>& wheel_joints,
                                const std::string& base_link) {
  UrdfRobotKeys out;
  // urdfdom explains a value it cannot parse through console_bridge, on lines of its own;
  // parseUrdf collects them, so the refusal stays one line and names the element.
  const UrdfBaseLink parsed = parseUrdfBaseLink(urdf_xml, base_link, false);
  if (!parsed.base) {
    out.error = parsed.error;
    return out;
  }
  if (parsed.base->inertial) {
    const urdf::Inertial& in = *parsed.base->inertial;
    const std::string where = "robot_description: link " + base_link + " <inertial>";
    setScalar(out, "robot.mass", in.mass, where + " mass");
    Eigen::Matrix3d inertia;
    inertia << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    const Eigen::Matrix3d R = rotation(in.origin.rotation);
    setScalar(out, "robot.inertia_z", (R * inertia * R.transpose())(2, 2), where + " inertia izz");
    ConfigValue cog;
    cog.kind = ConfigValue::Kind::kList;
    cog.items = {formatNumber(in.origin.position.x, 17), formatNumber(in.origin.position.y, 17), formatNumber(in.origin.position.z, 17)};
    out.keys["robot.cog"] = cog;
    out.origin["robot.cog"] = where + " origin xyz";
  }
  if (wheel_joints.empty()) return out;
  ConfigValue layout;
  layout.text = "custom";
  out.keys["robot.layout"] = layout;
  out.origin["robot.layout"] = "robot_description: wheel joints";
  double radius = -1.0;
  std::string radius_link;
  bool first_has_cylinder = false;
  std::string first_link;
  for (std::size_t i = 0; i < wheel_joints.size(); ++i) {
    const std::string& name = wheel_joints[i];
    const urdf::JointConstSharedPtr joint = parsed.model->getJoint(name);
    const std::string where = "robot_description: joint " + name;
    if (!joint) {
      out.error = where + ": missing (set ~wheel_joints to the URDF's wheel joint names)";
      return out;
    }
    if (joint->type != urdf::Joint::CONTINUOUS && joint->type != urdf::Joint::REVOLUTE) {
      out.error = where + ": must be continuous (a wheel)";
      return out;
    }
    if (joint->parent_link_name != base_link) {
      out.error = where + ": parent must be " + base_link + " (got " + joint->parent_link_name + ")";
      return out;
    }
    const urdf::Pose& pose = joint->parent_to_joint_origin_transform;
    if (std::abs(pose.position.z) > 1e-9) {
      out.error = where + ": origin z must be 0 (the origin is the contact point on the floor), got " +
                  formatNumber(pose.position.z, 17);
      return out;
    }
    const Eigen::Vector3d axis =
        rotation(pose.rotation) * Eigen::Vector3d(joint->axis.x, joint->axis.y, joint->axis.z);
    const Eigen::Vector3d drive = axis.cross(Eigen::Vector3d::UnitZ());
    if (drive.head<2>().norm() < 1e-6) {
      out.error = where + ": axis must be horizontal (a vertical axis drives nothing)";
      return out;
    }
    const std::string base_key = "robot.wheels." + std::to_string(i) + ".";
    setScalar(out, base_key + "x", pose.position.x, where + " origin x");
    setScalar(out, base_key + "y", pose.position.y, where + " origin y");
    setScalar(out, base_key + "drive_angle_deg", std::atan2(drive.y(), drive.x()) * 180.0 / M_PI,
              where + " axis x z");
    // Wheel radius from the child link's cylinder. Every wheel link gives it, or none does
    // (then the YAML's wheel_radius counts): urdfdom drops a cylinder whose radius it cannot
    // parse, and a wheel without one must not pass silently.
    const urdf::LinkConstSharedPtr child = parsed.model->getLink(joint->child_link_name);
    const urdf::Geometry* geometry = nullptr;
    if (child && child->collision && child->collision->geometry) geometry = child->collision->geometry.get();
    else if (child && child->visual && child->visual->geometry) geometry = child->visual->geometry.get();
    const bool has_cylinder = geometry && geometry->type == urdf::Geometry::CYLINDER;
    if (i == 0) {
      first_has_cylinder = has_cylinder;
      first_link = joint->child_link_name;
    } else if (has_cylinder != first_has_cylinder) {
      out.error = "robot_description: link " + (has_cylinder ? first_link : joint->child_link_name) +
                  ": no valid cylinder radius, while link " + (has_cylinder ? joint->child_link_name : first_link) +
                  " has one (every wheel link needs <cylinder radius=\"R\"> with R > 0, or none)";
      return out;
    }
    if (has_cylinder) {
      const double r = static_cast<const urdf::Cylinder*>(geometry)->radius;
      if (!std::isfinite(r) || r <= 0.0) {
        out.error = "robot_description: link " + joint->child_link_name + " cylinder radius: must be a finite number > 0 (got " +
                    formatNumber(r, 17) + ")";
        return out;
      }
      if (radius < 0) {
        radius = r;
        radius_link = joint->child_link_name;
      } else if (std::abs(r - radius) > 1e-9) {
        out.error = "robot_description: link " + joint->child_link_name + " cylinder radius " + formatNumber(r, 17) +
                    " differs from " + radius_link + "'s " + formatNumber(radius, 17) + " (one wheel radius)";
        return out;
      }
    }
  }
  if (radius > 0) setScalar(out, "robot.wheel_radius", radius, "robot_description: link " + radius_link + " cylinder radius");
  return out;
}

}  // namespace kiwi_controller

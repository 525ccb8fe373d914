#include "kiwi_controller/node/controller_params.hpp"

#include "kiwi_controller/node/controller_urdf.hpp"
#include "kiwi_controller/ros_common/rosparam_config.hpp"

#include <xmlrpcpp/XmlRpcValue.h>

#include <sched.h>

#include <cctype>
#include <cmath>
#include <functional>
#include <set>
#include <sstream>

namespace kiwi_controller {

namespace {

std::string format(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// Reads parameters one by one; each problem becomes its own line, the defaults are noted.
class ParamReader {
 public:
  ParamReader(const ros::NodeHandle& pnh, NodeParamsResult& result) : pnh_(pnh), result_(result) {}

  std::string name(const std::string& key) const { return pnh_.resolveName(key); }

  /// A number; `check` returns an empty string when the value is acceptable, else why not.
  void number(const std::string& key, double& value, const std::string& unit,
              const std::function<std::string(double)>& check) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam(key, v)) {
      log(key, format(value) + unit + " (default)");
      return;
    }
    double parsed;
    if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
      parsed = static_cast<int>(v);
    } else if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
      parsed = static_cast<double>(v);
    } else {
      fail(key, "expected a number");
      return;
    }
    if (!std::isfinite(parsed)) return fail(key, "must be finite (got " + format(parsed) + ")");
    const std::string why = check(parsed);
    if (!why.empty()) return fail(key, why + " (got " + format(parsed) + ")");
    value = parsed;
    log(key, format(value) + unit);
  }

  void text(const std::string& key, std::string& value, bool allow_empty = false) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam(key, v)) {
      log(key, "'" + value + "' (default)");
      return;
    }
    if (v.getType() != XmlRpc::XmlRpcValue::TypeString) return fail(key, "expected a string");
    const std::string s = static_cast<std::string>(v);
    if (s.empty() && !allow_empty) return fail(key, "must not be empty");
    value = s;
    log(key, "'" + value + "'");
  }

  void boolean(const std::string& key, bool& value) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam(key, v)) {
      log(key, std::string(value ? "true" : "false") + " (default)");
      return;
    }
    if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean) return fail(key, "expected true or false");
    value = static_cast<bool>(v);
    log(key, value ? "true" : "false");
  }

  /// A list of numbers, each checked.
  bool numbers(const std::string& key, std::vector<double>& values, std::size_t min_size, std::size_t max_size,
               const std::function<std::string(double)>& check) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam(key, v)) {
      log(key, list(values) + " (default)");
      return true;
    }
    if (v.getType() != XmlRpc::XmlRpcValue::TypeArray) {
      fail(key, "expected a list of numbers");
      return false;
    }
    if (static_cast<std::size_t>(v.size()) < min_size || static_cast<std::size_t>(v.size()) > max_size) {
      fail(key, "expected " + (min_size == max_size ? std::to_string(min_size)
                                                    : std::to_string(min_size) + ".." + std::to_string(max_size)) +
                    " entries (got " + std::to_string(v.size()) + ")");
      return false;
    }
    std::vector<double> parsed;
    for (int i = 0; i < v.size(); ++i) {
      double x;
      if (v[i].getType() == XmlRpc::XmlRpcValue::TypeInt) x = static_cast<int>(v[i]);
      else if (v[i].getType() == XmlRpc::XmlRpcValue::TypeDouble) x = static_cast<double>(v[i]);
      else {
        fail(key, "entry " + std::to_string(i) + " is not a number");
        return false;
      }
      const std::string why = std::isfinite(x) ? check(x) : "must be finite";
      if (!why.empty()) {
        fail(key, "entry " + std::to_string(i) + " " + why + " (got " + format(x) + ")");
        return false;
      }
      parsed.push_back(x);
    }
    values = parsed;
    log(key, list(values));
    return true;
  }

  void strings(const std::string& key, std::vector<std::string>& values) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam(key, v)) {
      std::string joined;
      for (const auto& s : values) joined += (joined.empty() ? "" : ", ") + s;
      log(key, "[" + joined + "] (default)");
      return;
    }
    if (v.getType() != XmlRpc::XmlRpcValue::TypeArray || v.size() == 0) return fail(key, "expected a list of names");
    std::vector<std::string> parsed;
    for (int i = 0; i < v.size(); ++i) {
      if (v[i].getType() != XmlRpc::XmlRpcValue::TypeString) return fail(key, "entry " + std::to_string(i) + " is not a name");
      parsed.push_back(static_cast<std::string>(v[i]));
    }
    values = parsed;
    std::string joined;
    for (const auto& s : values) joined += (joined.empty() ? "" : ", ") + s;
    log(key, "[" + joined + "]");
  }

  void fail(const std::string& key, const std::string& why) { result_.errors.push_back(name(key) + ": " + why); }

 private:
  void log(const std::string& key, const std::string& value) { result_.log_lines.push_back(name(key) + " = " + value); }
  static std::string list(const std::vector<double>& values) {
    std::string out = "[";
    for (std::size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + format(values[i]);
    return out + "]";
  }
  const ros::NodeHandle& pnh_;
  NodeParamsResult& result_;
};

std::function<std::string(double)> positive() {
  return [](double v) { return v > 0 ? std::string() : std::string("must be > 0"); };
}
std::function<std::string(double)> atLeast(double lo) {
  return [lo](double v) { return v >= lo ? std::string() : "must be >= " + format(lo); };
}
std::function<std::string(double)> within(double lo, double hi) {
  return [lo, hi](double v) {
    return v >= lo && v <= hi ? std::string() : "must be within " + format(lo) + ".." + format(hi);
  };
}

}  // namespace

NodeParamsResult loadNodeParams(const ros::NodeHandle& pnh) {
  NodeParamsResult result;
  NodeParams& p = result.params;
  ParamReader in(pnh, result);
  in.number("control_rate", p.drive.control_rate_hz, " Hz", within(1.0, 2000.0));
  in.number("cmd_vel_timeout", p.drive.cmd_vel_timeout_s, " s", positive());
  if (result.ok() && p.drive.cmd_vel_timeout_s < 2.0 / p.drive.control_rate_hz)
    in.fail("cmd_vel_timeout", "must be at least two control periods (" + format(2.0 / p.drive.control_rate_hz) +
                                   " s at control_rate " + format(p.drive.control_rate_hz) + " Hz)");
  in.number("absurd_command_factor", p.drive.absurd_command_factor, "", atLeast(1.0));
  in.number("tracking_tolerance", p.drive.tracking_tolerance_mps, " m/s", atLeast(0.0));
  in.text("can_interface", p.can_interface);
  std::vector<double> ids(p.node_ids.begin(), p.node_ids.end());
  if (in.numbers("node_ids", ids, 3, 3, [](double v) {
        return v == std::floor(v) && v >= 1 && v <= 127 ? std::string() : std::string("must be an integer 1..127");
      })) {
    std::set<double> unique(ids.begin(), ids.end());
    if (unique.size() != ids.size()) in.fail("node_ids", "must be distinct");
    else p.node_ids.assign(ids.begin(), ids.end());
  }
  in.number("heartbeat_timeout", p.heartbeat_timeout_s, " s", within(0.01, 10.0));
  in.number("fault_reset_retry", p.fault_reset_retry_s, " s", within(0.01, 10.0));
  in.number("encoder_counts_per_rev", p.encoder_counts_per_rev, "", [](double v) {
    return v == std::floor(v) && v >= 1 ? std::string() : std::string("must be an integer >= 1");
  });
  in.numbers("motor_direction", p.motor_direction, 3, 3,
             [](double v) { return v == 1 || v == -1 ? std::string() : std::string("must be +1 or -1"); });
  in.number("publish_rate", p.publish_rate_hz, " Hz", within(0.1, 1000.0));
  in.number("limits_publish_rate", p.limits_publish_rate_hz, " Hz (0 = every cycle)", within(0.0, 2000.0));
  in.text("odom_frame", p.odom_frame);
  in.text("base_frame", p.base_frame);
  in.boolean("publish_tf", p.publish_tf);
  std::vector<double> pose(p.pose_covariance_diagonal.begin(), p.pose_covariance_diagonal.end());
  if (in.numbers("pose_covariance_diagonal", pose, 6, 6, atLeast(0.0)))
    std::copy(pose.begin(), pose.end(), p.pose_covariance_diagonal.begin());
  std::vector<double> twist(p.twist_covariance_diagonal.begin(), p.twist_covariance_diagonal.end());
  if (in.numbers("twist_covariance_diagonal", twist, 6, 6, atLeast(0.0)))
    std::copy(twist.begin(), twist.end(), p.twist_covariance_diagonal.begin());
  double priority = p.realtime_priority;
  in.number("realtime_priority", priority, " (SCHED_FIFO, 0 = normal scheduling)", [](double v) {
    return v == std::floor(v) && v >= 0 && v <= 99 ? std::string() : std::string("must be an integer 0..99");
  });
  p.realtime_priority = static_cast<int>(priority);
  in.boolean("lock_memory", p.lock_memory);
  double cpu = p.loop_cpu;
  in.number("loop_cpu", cpu, " (-1 = any CPU)", [](double v) {
    return v == std::floor(v) && v >= -1 && v < CPU_SETSIZE ? std::string() : std::string("must be an integer -1..1023");
  });
  p.loop_cpu = static_cast<int>(cpu);
  double busy_wait_us = p.busy_wait_s * 1e6;
  in.number("busy_wait_us", busy_wait_us, " us", within(0.0, 1000.0));
  p.busy_wait_s = busy_wait_us * 1e-6;
  if (result.ok() && p.busy_wait_s >= 1.0 / p.drive.control_rate_hz)
    in.fail("busy_wait_us", "must be shorter than one control period (" + format(1e6 / p.drive.control_rate_hz) + " us)");
  in.number("phase_space_rate", p.phase_space_rate_hz, " Hz (0 = off)", within(0.0, 100.0));
  in.strings("wheel_joints", p.wheel_joints);
  if (p.wheel_joints.size() != 3) in.fail("wheel_joints", "expected 3 names (a kiwi robot)");
  in.text("timing_report_path", p.timing_report_path, true);
  return result;
}

namespace {

bool isGeometryKey(const std::string& key) {
  static const char* const kGeometry[] = {"robot.layout", "robot.base_radius", "robot.first_wheel_angle_deg"};
  for (const char* g : kGeometry)
    if (key == g) return true;
  return key.compare(0, 13, "robot.wheels.") == 0;
}

// "robot.wheels.0.x" → "/node/robot/wheels/0/x"
std::string rosName(const std::string& yaml_param_name, const std::string& key) {
  std::string path = key.substr(6);
  for (char& c : path)
    if (c == '.') c = '/';
  return yaml_param_name + "/" + path;
}

}  // namespace

RobotParamsResult mergeRobotParams(const std::string& urdf_xml, const FlatConfig& yaml_flat,
                                   const std::string& yaml_param_name, const std::vector<std::string>& wheel_joints,
                                   const std::string& base_link) {
  RobotParamsResult result;
  FlatConfig merged;
  std::map<std::string, std::string> origin;  // key → where it came from
  if (!urdf_xml.empty()) {
    bool yaml_has_geometry = false;
    for (const auto& kv : yaml_flat) yaml_has_geometry |= isGeometryKey(kv.first);
    // The wheel layout is taken as a whole from one source: the YAML's when it has one.
    const UrdfRobotKeys urdf = robotKeysFromUrdf(urdf_xml, yaml_has_geometry ? std::vector<std::string>{} : wheel_joints,
                                                 base_link);
    if (!urdf.ok()) {
      result.error = urdf.error;
      return result;
    }
    for (const auto& kv : urdf.keys) {
      merged[kv.first] = kv.second;
      origin[kv.first] = urdf.origin.at(kv.first);
    }
    if (yaml_has_geometry) result.log_lines.push_back("wheel layout: from " + yaml_param_name + " (overrides the URDF's wheel joints)");
    else result.log_lines.push_back("wheel layout: from robot_description joints");
  }
  for (const auto& kv : yaml_flat) {
    if (origin.count(kv.first)) result.log_lines.push_back(rosName(yaml_param_name, kv.first) + " overrides " + origin[kv.first]);
    merged[kv.first] = kv.second;
    origin[kv.first] = rosName(yaml_param_name, kv.first);
  }
  if (merged.empty()) {
    result.error = yaml_param_name + ": missing, and no robot_description (load a robot YAML, e.g. config/ethon.yaml)";
    return result;
  }
  for (const auto& kv : origin) result.log_lines.push_back(kv.first.substr(6) + " from " + kv.second);
  RobotConfigResult parsed = parseRobotConfig(merged);
  for (const auto& note : parsed.notes) result.log_lines.push_back(note);
  result.params = parsed.params;
  if (!parsed.ok()) {
    // Name the parameter as its author wrote it: the URDF element or the ROS parameter.
    std::string error = parsed.error;
    const std::size_t colon = error.find(':');
    const std::string key = error.substr(0, colon);
    if (key.compare(0, 6, "robot.") == 0) {
      // A validation message may name a field ("robot.wheels[0].radius") that is not a key.
      std::string lookup = key;
      auto it = origin.find(lookup);
      if (it == origin.end() && key.compare(0, 13, "robot.wheels[") == 0 && origin.count("robot.wheel_radius") &&
          key.find("radius") != std::string::npos)
        it = origin.find("robot.wheel_radius");
      if (it == origin.end() && key == "robot.wheels" && origin.count("robot.layout")) it = origin.find("robot.layout");
      if (it != origin.end()) error = it->second + error.substr(colon);
      else error = rosName(yaml_param_name, key) + error.substr(colon);
    }
    result.error = error;
  }
  return result;
}

RobotParamsResult loadRobotParams(const ros::NodeHandle& nh, const ros::NodeHandle& pnh,
                                  const std::vector<std::string>& wheel_joints, const std::string& base_link) {
  std::string urdf_xml;
  nh.getParam("robot_description", urdf_xml);
  const std::string yaml_name = pnh.resolveName("robot");
  FlatConfig flat;
  XmlRpc::XmlRpcValue tree;
  if (pnh.getParam("robot", tree)) {
    const std::string error = flattenXmlRpc(tree, "robot", flat);
    if (!error.empty()) {
      RobotParamsResult r;
      r.error = rosName(yaml_name, error.substr(0, error.find(':'))) + error.substr(error.find(':'));
      return r;
    }
  }
  return mergeRobotParams(urdf_xml, flat, yaml_name, wheel_joints, base_link);
}

master::MasterConfig makeMasterConfig(const NodeParams& node, const RobotParams& robot) {
  master::MasterConfig c;
  c.node_ids = node.node_ids;
  for (std::size_t i = 0; i < node.node_ids.size(); ++i) {
    master::WheelScaling s;
    s.wheel_radius_m = i < robot.wheels.size() ? robot.wheels[i].radius_m : 0.0;
    s.gear_ratio = robot.motor.gear_ratio;
    s.encoder_counts_per_rev = node.encoder_counts_per_rev;
    s.direction = node.motor_direction[i];
    c.scaling.push_back(s);
  }
  c.heartbeat_timeout_s = node.heartbeat_timeout_s;
  c.fault_reset_retry_s = node.fault_reset_retry_s;
  // Feedback is stale after five control periods (at least 20 ms).
  c.feedback_timeout_s = std::max(0.02, 5.0 / node.drive.control_rate_hz);
  return c;
}

}  // namespace kiwi_controller

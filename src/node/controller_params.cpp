#include "kiwi_controller/node/controller_params.hpp"

#include "kiwi_controller/node/controller_urdf.hpp"
#include "kiwi_controller/can/udp_bus_transport.h"
#include "kiwi_controller/ros_common/rosparam_config.hpp"
#include "kiwi_controller/common/format_number.hpp"

#include <xmlrpcpp/XmlRpcValue.h>

#include <sched.h>

#include <cctype>
#include <cmath>
#include <sstream>

namespace kiwi_controller {

namespace {

// Reads parameters one by one; each problem becomes its own line, the defaults are noted.
// Only types and list lengths are checked here; the ranges are the structs' validate().
class ParamReader {
 public:
  ParamReader(const ros::NodeHandle& pnh, NodeParamsResult& result) : pnh_(pnh), result_(result) {}

  std::string name(const std::string& key) const { return pnh_.resolveName(key); }

  void number(const std::string& key, double& value, const std::string& unit) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam(key, v)) return log(key, formatNumber(value) + unit + " (default)");
    double parsed;
    if (!toNumber(v, parsed)) return fail(key, "expected a number");
    value = parsed;
    log(key, formatNumber(value) + unit);
  }

  /// An integer within [low, high], the range of the field's type.
  void integer(const std::string& key, int& value, const std::string& unit, int low, int high) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam(key, v)) return log(key, std::to_string(value) + unit + " (default)");
    double parsed;
    if (!toNumber(v, parsed) || parsed != std::floor(parsed) || parsed < low || parsed > high)
      return fail(key, "expected an integer");
    value = static_cast<int>(parsed);
    log(key, std::to_string(value) + unit);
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

  /// A list of exactly `size` numbers; `values` keeps its defaults when the parameter is not
  /// set. False when set but not such a list (the failure is recorded).
  bool numbers(const std::string& key, std::vector<double>& values, std::size_t size) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam(key, v)) {
      log(key, list(values) + " (default)");
      return true;
    }
    if (v.getType() != XmlRpc::XmlRpcValue::TypeArray) {
      fail(key, "expected a list of numbers");
      return false;
    }
    if (static_cast<std::size_t>(v.size()) != size) {
      fail(key, "expected " + std::to_string(size) + " entries (got " + std::to_string(v.size()) + ")");
      return false;
    }
    std::vector<double> parsed(size);
    for (int i = 0; i < v.size(); ++i)
      if (!toNumber(v[i], parsed[i])) {
        fail(key, "entry " + std::to_string(i) + " is not a number");
        return false;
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

  /// A parameter under a name from before the units were in the names: refused, so that a
  /// launch file setting it does not silently run on the default.
  void renamed(const std::string& old_key, const std::string& new_key) {
    if (pnh_.hasParam(old_key))
      fail(old_key, "renamed to " + name(new_key) + " (the unit is in the name now); set that instead");
  }

  void fail(const std::string& key, const std::string& why) { result_.errors.push_back(name(key) + ": " + why); }

 private:
  static bool toNumber(XmlRpc::XmlRpcValue& v, double& out) {
    if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) out = static_cast<int>(v);
    else if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) out = static_cast<double>(v);
    else return false;
    return true;
  }
  void log(const std::string& key, const std::string& value) { result_.log_lines.push_back(name(key) + " = " + value); }
  static std::string list(const std::vector<double>& values) {
    std::string out = "[";
    for (std::size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + formatNumber(values[i]);
    return out + "]";
  }
  const ros::NodeHandle& pnh_;
  NodeParamsResult& result_;
};

// "must be within 0.1..1000 Hz (got 0)" unless low ≤ value ≤ high.
std::string within(const std::string& key, double value, double low, double high, const std::string& unit) {
  if (std::isfinite(value) && value >= low && value <= high) return {};
  return key + ": must be within " + formatNumber(low) + ".." + formatNumber(high) + unit + " (got " + formatNumber(value) + ")";
}

}  // namespace

namespace {
// Bit rates as written in a launch file, "1000000" rather than "1e+06".
std::string bitsPerSecond(double value) {
  if (value == std::floor(value) && std::fabs(value) < 1e15) return std::to_string(static_cast<long long>(value));
  return formatNumber(value, 12);
}
}  // namespace

std::string bitrateFromInterface(const std::string& can_interface, bool can_bitrate_bps_set, double& can_bitrate_bps) {
  if (can_interface.rfind("udp://", 0) != 0) return "";
  can::UdpBusAddress address;
  std::string parse_error;
  // A bad URL is openTransport's to refuse, with its own message.
  if (!can::parseUdpBusUrl(can_interface, &address, &parse_error) || address.bitrate_bps == 0) return "";
  const double interface_bps = address.bitrate_bps;
  if (!can_bitrate_bps_set) {
    can_bitrate_bps = interface_bps;
    return "";
  }
  if (can_bitrate_bps == interface_bps) return "";
  return bitsPerSecond(can_bitrate_bps) + " bit/s disagrees with can_interface '" + can_interface + "' (" +
         bitsPerSecond(interface_bps) + " bit/s): set one of them, or both the same";
}

std::string dataBitrateFromInterface(const std::string& can_interface, bool can_data_bitrate_bps_set,
                                     double& can_data_bitrate_bps) {
  if (can_interface.rfind("udp://", 0) != 0) return "";
  can::UdpBusAddress address;
  std::string parse_error;
  if (!can::parseUdpBusUrl(can_interface, &address, &parse_error) || address.bitrate_bps == 0) return "";
  const double interface_bps = address.data_bitrate_bps != 0 ? address.data_bitrate_bps : address.bitrate_bps;
  if (!can_data_bitrate_bps_set) {
    can_data_bitrate_bps = interface_bps;
    return "";
  }
  if (can_data_bitrate_bps == interface_bps) return "";
  return bitsPerSecond(can_data_bitrate_bps) + " bit/s disagrees with can_interface '" + can_interface +
         "' (data phase " + bitsPerSecond(interface_bps) + " bit/s): set one of them, or both the same";
}

NodeParamsResult loadNodeParams(const ros::NodeHandle& pnh) {
  NodeParamsResult result;
  NodeParams& p = result.params;
  ParamReader in(pnh, result);
  static const char* const kRenamed[][2] = {
      {"control_rate", "control_rate_hz"},         {"cmd_vel_timeout", "cmd_vel_timeout_s"},
      {"tracking_tolerance", "tracking_tolerance_mps"}, {"heartbeat_timeout", "heartbeat_timeout_s"},
      {"fault_reset_retry", "fault_reset_retry_s"}, {"publish_rate", "publish_rate_hz"},
      {"limits_publish_rate", "limits_publish_rate_hz"}, {"phase_space_rate", "phase_space_rate_hz"},
  };
  for (const auto& r : kRenamed) in.renamed(r[0], r[1]);
  in.number("control_rate_hz", p.drive.control_rate_hz, " Hz");
  in.number("cmd_vel_timeout_s", p.drive.cmd_vel_timeout_s, " s");
  in.number("absurd_command_factor", p.drive.absurd_command_factor, "");
  in.number("tracking_tolerance_mps", p.drive.tracking_tolerance_mps, " m/s");
  in.boolean("force_limits", p.drive.force_limits);
  in.number("force_limit_friction_fraction", p.drive.force_limit_friction_fraction, "");
  in.boolean("fault_aware_braking", p.drive.fault_aware_braking);
  in.text("can_interface", p.can_interface);
  in.number("can_bitrate_bps", p.can_bitrate_bps, " bit/s");
  in.number("can_bus_load_limit", p.can_bus_load_limit, "");
  const bool bitrate_set = pnh.hasParam("can_bitrate_bps");
  const std::string bitrate_error = bitrateFromInterface(p.can_interface, bitrate_set, p.can_bitrate_bps);
  can::UdpBusAddress bus_address;
  std::string bus_error;
  const bool interface_bitrate = p.can_interface.rfind("udp://", 0) == 0 &&
                                 can::parseUdpBusUrl(p.can_interface, &bus_address, &bus_error) &&
                                 bus_address.bitrate_bps != 0;
  if (!bitrate_error.empty()) in.fail("can_bitrate_bps", bitrate_error);
  else if (!bitrate_set && interface_bitrate)  // also when it equals the default
    result.log_lines.push_back(in.name("can_bitrate_bps") + " = " + bitsPerSecond(p.can_bitrate_bps) + " bit/s (from can_interface)");
  in.boolean("can_fd", p.can_fd);
  in.number("can_data_bitrate_bps", p.can_data_bitrate_bps, " bit/s");
  if (p.can_fd) {
    const bool data_set = pnh.hasParam("can_data_bitrate_bps");
    const std::string data_error = dataBitrateFromInterface(p.can_interface, data_set, p.can_data_bitrate_bps);
    if (!data_error.empty()) in.fail("can_data_bitrate_bps", data_error);
    else if (!data_set && interface_bitrate)
      result.log_lines.push_back(in.name("can_data_bitrate_bps") + " = " + bitsPerSecond(p.can_data_bitrate_bps) +
                                 " bit/s (from can_interface)");
  }
  in.boolean("drive_commissioning", p.drive_commissioning);
  std::string profile = master::toString(p.master.profile);
  in.text("drive_profile", profile);
  if (!master::parseDriveProfile(profile, p.master.profile))
    in.fail("drive_profile", "must be 'kiwi' (the in-tree amplifier's default PDOs) or 'cia402' (standard objects "
                             "mapped by SDO) (got '" + profile + "')");
  int heartbeat_ms = p.commissioning.heartbeat_period_ms;
  in.integer("drive_heartbeat_period_ms", heartbeat_ms, " ms", 0, 65535);
  p.commissioning.heartbeat_period_ms = static_cast<std::uint16_t>(heartbeat_ms);
  in.number("drive_sdo_timeout_s", p.commissioning.sdo_timeout_s, " s");
  in.number("drive_boot_timeout_s", p.commissioning.boot_timeout_s, " s");
  std::vector<double> vendors(3, -1.0), products(3, -1.0);  // -1 = not checked
  if (in.numbers("drive_vendor_ids", vendors, 3) && in.numbers("drive_product_codes", products, 3)) {
    p.commissioning.expected.resize(3);
    for (std::size_t i = 0; i < 3; ++i) {
      for (double v : {vendors[i], products[i]})
        if (v != std::floor(v)) in.fail(v == vendors[i] ? "drive_vendor_ids" : "drive_product_codes",
                                        "entry " + std::to_string(i) + " is not an integer (got " + formatNumber(v) + ")");
      p.commissioning.expected[i] = {static_cast<std::int64_t>(vendors[i]), static_cast<std::int64_t>(products[i])};
    }
  }
  // The master's per-wheel fields, read as the node's lists.
  master::MasterConfig& m = p.master;
  std::vector<double> ids(m.node_ids.begin(), m.node_ids.end());
  if (in.numbers("node_ids", ids, 3)) {
    for (std::size_t i = 0; i < ids.size(); ++i)
      if (ids[i] != std::floor(ids[i]) || ids[i] < 0 || ids[i] > 255)  // the field is a byte
        in.fail("node_ids", "entry " + std::to_string(i) + " is not a node id byte (got " + formatNumber(ids[i]) + ")");
    if (result.ok()) m.node_ids.assign(ids.begin(), ids.end());
  }
  m.scaling.resize(m.node_ids.size());
  in.integer("feedback_tpdo2_divider", m.tpdo2_sync_divider, " (TPDO2 on every n-th SYNC)", -1000000, 1000000);
  in.number("heartbeat_timeout_s", m.heartbeat_timeout_s, " s");
  in.number("fault_reset_retry_s", m.fault_reset_retry_s, " s");
  double counts = m.scaling[0].encoder_counts_per_rev;
  in.number("encoder_counts_per_rev", counts, "");
  std::vector<double> direction;
  for (const auto& s : m.scaling) direction.push_back(s.direction);
  in.numbers("motor_direction", direction, m.scaling.size());
  std::vector<double> velocity_unit;
  for (const auto& s : m.scaling) velocity_unit.push_back(s.velocity_unit_rad_s);
  in.numbers("drive_velocity_unit_rad_s", velocity_unit, m.scaling.size());
  for (std::size_t i = 0; i < m.scaling.size(); ++i) {
    m.scaling[i].encoder_counts_per_rev = counts;
    m.scaling[i].direction = direction[i];
    m.scaling[i].velocity_unit_rad_s = velocity_unit[i];
  }
  in.number("publish_rate_hz", p.publish_rate_hz, " Hz");
  in.number("limits_publish_rate_hz", p.limits_publish_rate_hz, " Hz (0 = every cycle)");
  in.text("odom_frame", p.odom_frame);
  in.text("base_frame", p.base_frame);
  in.boolean("publish_tf", p.publish_tf);
  in.boolean("live_mass_properties", p.live_mass_properties);
  in.boolean("friction_estimation", p.friction_estimation);
  in.number("friction_recovery_rate_per_s", p.friction_recovery_rate_per_s, " 1/s");
  in.number("imu_timeout_s", p.imu_timeout_s, " s");
  std::vector<double> pose(p.pose_covariance_diagonal.begin(), p.pose_covariance_diagonal.end());
  if (in.numbers("pose_covariance_diagonal", pose, 6)) std::copy(pose.begin(), pose.end(), p.pose_covariance_diagonal.begin());
  std::vector<double> twist(p.twist_covariance_diagonal.begin(), p.twist_covariance_diagonal.end());
  if (in.numbers("twist_covariance_diagonal", twist, 6))
    std::copy(twist.begin(), twist.end(), p.twist_covariance_diagonal.begin());
  in.integer("realtime_priority", p.realtime_priority, " (SCHED_FIFO, 0 = normal scheduling)", -1000000, 1000000);
  in.boolean("lock_memory", p.lock_memory);
  in.integer("loop_cpu", p.loop_cpu, " (-1 = any CPU)", -1000000, 1000000);
  in.number("busy_wait_us", p.busy_wait_us, " us");
  in.number("phase_space_rate_hz", p.phase_space_rate_hz, " Hz (0 = off)");
  in.text("phase_space_frame", p.phase_space.frame_id);
  std::vector<double> ps_origin(p.phase_space.origin_m.data(), p.phase_space.origin_m.data() + 3);
  if (in.numbers("phase_space_origin_m", ps_origin, 3))
    p.phase_space.origin_m = Eigen::Vector3d(ps_origin[0], ps_origin[1], ps_origin[2]);
  in.boolean("phase_space_flat", p.phase_space.flat);
  in.integer("phase_space_columns", p.phase_space.columns, "", -1000000, 1000000);
  in.number("phase_space_scale", p.phase_space.scale, "");
  p.phase_space.robot_frame_id = p.base_frame;
  in.strings("wheel_joints", p.wheel_joints);
  in.text("timing_report_path", p.timing_report_path, true);
  return result;
}

std::vector<std::string> validate(const NodeParams& p) {
  std::vector<std::string> errors;
  auto check = [&errors](const std::string& error) {
    if (!error.empty()) errors.push_back(error);
  };
  const std::string drive = master::validate(p.drive);
  check(drive);
  check(within("publish_rate_hz", p.publish_rate_hz, 0.1, 1000.0, " Hz"));
  if (!(p.can_bitrate_bps == 0.0 || (p.can_bitrate_bps >= 10e3 && p.can_bitrate_bps <= 1e6)))
    errors.push_back("can_bitrate_bps: must be 0 (not checked) or within 10000..1000000 bit/s (got " +
                     formatNumber(p.can_bitrate_bps) + ")");
  check(within("can_bus_load_limit", p.can_bus_load_limit, 0.05, 1.0, ""));
  if (p.can_fd && p.can_bitrate_bps > 0 &&
      !(p.can_data_bitrate_bps >= p.can_bitrate_bps && p.can_data_bitrate_bps <= 8e6))
    errors.push_back("can_data_bitrate_bps: must be within can_bitrate_bps (" + bitsPerSecond(p.can_bitrate_bps) +
                     ")..8000000 bit/s with can_fd (got " + bitsPerSecond(p.can_data_bitrate_bps) + ")");
  // a bad heartbeat_timeout_s is the master's line (validateMaster), not also the commissioning's
  const bool heartbeat_timeout_valid = p.master.heartbeat_timeout_s >= 0.01 && p.master.heartbeat_timeout_s <= 10.0;
  if (p.drive_commissioning && heartbeat_timeout_valid)
    check(master::validate(p.commissioning, p.master.node_ids.size(), p.master.heartbeat_timeout_s));
  else if (p.master.profile == master::DriveProfile::kCia402)
    errors.push_back("drive_profile: 'cia402' needs drive_commissioning true (its PDOs are mapped by SDO at start-up)");
  check(within("limits_publish_rate_hz", p.limits_publish_rate_hz, 0.0, 2000.0, " Hz"));
  for (int i = 0; i < 6; ++i) {
    const double pose = p.pose_covariance_diagonal[i], twist = p.twist_covariance_diagonal[i];
    if (!(std::isfinite(pose) && pose >= 0.0))
      errors.push_back("pose_covariance_diagonal[" + std::to_string(i) + "]: must be >= 0 (got " + formatNumber(pose) + ")");
    if (!(std::isfinite(twist) && twist >= 0.0))
      errors.push_back("twist_covariance_diagonal[" + std::to_string(i) + "]: must be >= 0 (got " + formatNumber(twist) + ")");
  }
  check(within("realtime_priority", p.realtime_priority, 0, 99, " (SCHED_FIFO)"));
  check(within("loop_cpu", p.loop_cpu, -1, CPU_SETSIZE - 1, ""));
  const std::string busy_wait = within("busy_wait_us", p.busy_wait_us, 0.0, 1000.0, " us");
  check(busy_wait);
  if (busy_wait.empty() && drive.empty() && p.busy_wait_us >= 1e6 / p.drive.control_rate_hz)
    errors.push_back("busy_wait_us: must be shorter than one control period (" + formatNumber(1e6 / p.drive.control_rate_hz) +
                     " us) (got " + formatNumber(p.busy_wait_us) + ")");
  check(within("phase_space_rate_hz", p.phase_space_rate_hz, 0.0, 100.0, " Hz"));
  check(validatePhaseSpaceMarkerOptions(p.phase_space, "phase_space_"));
  // The same check as the robot's friction and dynamic_reconfigure (validateFrictionSettings);
  // μ and friction_safety are the robot's, checked with the robot (validateFriction).
  estimation::FrictionSettings friction;
  friction.friction_coefficient = 1.0;
  friction.friction_recovery_rate_per_s = p.friction_recovery_rate_per_s;
  check(estimation::validateFrictionSettings(friction));
  check(within("imu_timeout_s", p.imu_timeout_s, 0.005, 1.0, " s"));
  if (p.wheel_joints.size() != 3)
    errors.push_back("wheel_joints: expected 3 names, a kiwi robot's (got " + std::to_string(p.wheel_joints.size()) + ")");
  return errors;
}

estimation::FrictionSettings makeFrictionSettings(const NodeParams& node, const RobotParams& robot) {
  return estimation::frictionSettingsFrom(robot, node.friction_estimation, node.friction_recovery_rate_per_s);
}

estimation::EstimatorConfig makeEstimatorConfig(const NodeParams& node) {
  estimation::EstimatorConfig c;
  c.imu_timeout_s = node.imu_timeout_s;
  return c;
}

std::string validateFriction(const NodeParams& node, const RobotParams& robot) {
  return estimation::validateFrictionSettings(makeFrictionSettings(node, robot));
}

std::string validateMaster(const master::MasterConfig& config) {
  const std::string error = master::validate(config);
  // "scaling[i].<field>": the node sets encoder counts for every wheel at once and the
  // direction per wheel.
  const std::string prefix = "scaling[", divider = "tpdo2_sync_divider:";
  if (error.compare(0, divider.size(), divider) == 0) return "feedback_tpdo2_divider:" + error.substr(divider.size());
  if (error.compare(0, prefix.size(), prefix) != 0) return error;
  const std::size_t close = error.find("].");
  const std::string index = error.substr(prefix.size(), close - prefix.size());
  const std::size_t colon = error.find(':');
  const std::string field = error.substr(close + 2, colon - close - 2);
  if (field == "encoder_counts_per_rev") return "encoder_counts_per_rev" + error.substr(colon);
  if (field == "direction") return "motor_direction[" + index + "]" + error.substr(colon);
  if (field == "velocity_unit_rad_s") return "drive_velocity_unit_rad_s[" + index + "]" + error.substr(colon);
  return error;  // radius and gear ratio: the robot's, validated with the robot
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
  master::MasterConfig c = node.master;
  for (std::size_t i = 0; i < c.scaling.size(); ++i) {
    c.scaling[i].wheel_radius_m = i < robot.wheels.size() ? robot.wheels[i].radius_m : 0.0;
    c.scaling[i].gear_ratio = robot.motor.gear_ratio;
    c.scaling[i].rated_torque_Nm = ratedMotorTorque_Nm(robot.motor);
  }
  // Feedback is stale after five control periods (at least 20 ms).
  c.feedback_timeout_s = std::max(0.02, 5.0 / node.drive.control_rate_hz);
  return c;
}

bool forceBudgetOn(const NodeParams& node, const master::MasterConfig& m) {
  bool budget = node.drive.force_limits;
  for (const auto& s : m.scaling) budget = budget && s.rated_torque_Nm > 0;
  return budget;
}

master::BusTrafficConfig makeBusTraffic(const NodeParams& node, const master::MasterConfig& m) {
  master::BusTrafficConfig t;
  t.profile = m.profile;
  t.drives = static_cast<int>(m.node_ids.size());
  t.control_rate_hz = node.drive.control_rate_hz;
  t.force_budget = forceBudgetOn(node, m);
  t.sync_counter = m.sync_counter;
  // Without commissioning nothing writes 0x1801:02: the drives keep their power-on type (1).
  t.status_pdo_sync_divider = node.drive_commissioning ? m.tpdo2_sync_divider : 1;
  // FD framing: every frame FD with BRS; the ratio only means something with a bitrate.
  if (node.can_fd && node.can_bitrate_bps > 0) t.fd_data_ratio = node.can_data_bitrate_bps / node.can_bitrate_bps;
  return t;
}

}  // namespace kiwi_controller

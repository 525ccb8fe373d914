// Robot parameters from URDF + YAML (precedence, equivalence with config/ethon.yaml,
// one-line errors) and the node binary refusing to start on each bad parameter.
#include "kiwi_controller/node/controller_params.hpp"
#include "kiwi_controller/ros_common/rosparam_config.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <fstream>
#include <sstream>
#include <sys/wait.h>

using namespace kiwi_controller;

namespace {

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::string kSource = KIWI_SOURCE_DIR;
const std::vector<std::string> kJoints = {"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"};

FlatConfig yaml(const std::string& path) {
  FlatConfig flat;
  EXPECT_EQ(loadYamlFlatConfig(path, flat), "");
  // Only the robot section (controller.yaml also holds the node's parameters).
  FlatConfig robot;
  for (const auto& kv : flat)
    if (kv.first.compare(0, 6, "robot.") == 0) robot.insert(kv);
  return robot;
}

}  // namespace

TEST(RobotParams, UrdfPlusControllerYamlIsTheSameRobotAsEthonYaml) {
  const RobotParamsResult from_urdf = mergeRobotParams(readFile(kSource + "/config/ethon.urdf"),
                                                       yaml(kSource + "/config/controller.yaml"), "/n/robot", kJoints,
                                                       "base_link");
  ASSERT_TRUE(from_urdf.ok()) << from_urdf.error;
  const RobotConfigResult from_yaml = parseRobotConfig(yaml(kSource + "/config/ethon.yaml"));
  ASSERT_TRUE(from_yaml.ok()) << from_yaml.error;
  const RobotParams& a = from_urdf.params;
  const RobotParams& b = from_yaml.params;
  ASSERT_EQ(a.wheels.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR((a.wheels[i].contact_m - b.wheels[i].contact_m).norm(), 0.0, 1e-12) << "wheel " << i + 1;
    EXPECT_NEAR((a.wheels[i].drive_direction - b.wheels[i].drive_direction).norm(), 0.0, 1e-12) << "wheel " << i + 1;
    EXPECT_DOUBLE_EQ(a.wheels[i].radius_m, 0.05);
    EXPECT_DOUBLE_EQ(a.wheels[i].max_rim_speed_mps, 1.0);
  }
  EXPECT_DOUBLE_EQ(a.mass_kg, 37.0);
  EXPECT_DOUBLE_EQ(a.inertia_z_kgm2, 20.0);
  EXPECT_NEAR((a.cog_m - Eigen::Vector3d(-0.02, 0.02, 0.35)).norm(), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(a.usableFriction(), b.usableFriction());
  // The log says where each value came from.
  auto logged = [&](const std::string& text) {
    for (const auto& l : from_urdf.log_lines)
      if (l == text) return true;
    return false;
  };
  EXPECT_TRUE(logged("mass from robot_description: link base_link <inertial> mass"));
  EXPECT_TRUE(logged("wheels.1.x from robot_description: joint wheel_2_joint origin x"));
  EXPECT_TRUE(logged("friction_coefficient from /n/robot/friction_coefficient"));
}

TEST(RobotParams, YamlValuesOverrideTheUrdf) {
  FlatConfig flat = yaml(kSource + "/config/controller.yaml");
  flat["robot.mass"].text = "40";
  ConfigValue cog;
  cog.kind = ConfigValue::Kind::kList;
  cog.items = {"0", "0", "0.2"};
  flat["robot.cog"] = cog;
  const RobotParamsResult r =
      mergeRobotParams(readFile(kSource + "/config/ethon.urdf"), flat, "/n/robot", kJoints, "base_link");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_DOUBLE_EQ(r.params.mass_kg, 40.0);
  EXPECT_DOUBLE_EQ(r.params.cog_m.z(), 0.2);
  EXPECT_DOUBLE_EQ(r.params.inertia_z_kgm2, 20.0);  // still the URDF's
  bool said = false;
  for (const auto& l : r.log_lines) said |= l == "/n/robot/mass overrides robot_description: link base_link <inertial> mass";
  EXPECT_TRUE(said);
  // A YAML wheel layout replaces the URDF's joints as a whole.
  FlatConfig full = yaml(kSource + "/config/ethon.yaml");
  full["robot.base_radius"].text = "0.25";
  const RobotParamsResult g =
      mergeRobotParams(readFile(kSource + "/config/ethon.urdf"), full, "/n/robot", kJoints, "base_link");
  ASSERT_TRUE(g.ok()) << g.error;
  EXPECT_NEAR(g.params.wheels[0].contact_m.y(), 0.25, 1e-12);
}

TEST(RobotParams, UrdfErrorsNameTheUrdfElement) {
  const std::string urdf = readFile(kSource + "/config/ethon.urdf");
  const FlatConfig flat = yaml(kSource + "/config/controller.yaml");
  struct Case {
    std::string from, to, expected;
  };
  const std::vector<Case> cases = {
      {"<mass value=\"37.0\"/>", "<mass value=\"-1\"/>",
       "robot_description: link base_link <inertial> mass: must be a finite number > 0 (got -1)"},
      {"izz=\"20.0\"", "izz=\"0\"",
       "robot_description: link base_link <inertial> inertia izz: must be a finite number > 0 (got 0)"},
      {"name=\"wheel_2_joint\"", "name=\"wheel_two\"",
       "robot_description: joint wheel_2_joint: missing (set ~wheel_joints to the URDF's wheel joint names)"},
      {"<origin xyz=\"-0.02 0.02 0.35\"", "<origin xyz=\"-0.02 0.02 -0.1\"",
       "robot_description: link base_link <inertial> origin xyz: height z must be >= 0 (got -0.1)"},
  };
  for (const auto& c : cases) {
    std::string edited = urdf;
    const std::size_t at = edited.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    edited.replace(at, c.from.size(), c.to);
    const RobotParamsResult r = mergeRobotParams(edited, flat, "/n/robot", kJoints, "base_link");
    EXPECT_EQ(r.error, c.expected);
  }
  // urdfdom's own reason, captured into the one line.
  const std::string not_xml = mergeRobotParams("<robot", flat, "/n/robot", kJoints, "base_link").error;
  EXPECT_EQ(not_xml, "robot_description: not a valid URDF (urdfdom: Failed to read Element name)");
}

namespace {

struct NodeRun {
  int exit_code;
  std::vector<std::string> stderr_lines;
};

// Runs the node binary as `name` (its private parameters already set) until it exits.
NodeRun runNode(const std::string& name) {
  const std::string err = "/tmp/kiwi_node_params_" + name + ".err";
  const std::string command = std::string(KIWI_NODE_BIN) + " __name:=" + name + " > /dev/null 2> " + err;
  const int status = std::system(("timeout 20 " + command).c_str());
  NodeRun r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, {}};
  std::ifstream in(err);
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) r.stderr_lines.push_back(line);
  return r;
}

void loadEthon(const std::string& ns) {
  XmlRpc::XmlRpcValue robot;
  FlatConfig flat;
  ASSERT_EQ(loadYamlFlatConfig(kSource + "/config/ethon.yaml", flat), "");
  ros::param::del(ns);
  for (const auto& kv : flat) {
    std::string key = kv.first;
    for (char& c : key)
      if (c == '.') c = '/';
    if (kv.second.kind == ConfigValue::Kind::kList) {
      std::vector<double> v;
      for (const auto& item : kv.second.items) v.push_back(std::stod(item));
      ros::param::set(ns + "/" + key, v);
    } else {
      char* end = nullptr;
      const double d = std::strtod(kv.second.text.c_str(), &end);
      if (*end == '\0') ros::param::set(ns + "/" + key, d);
      else ros::param::set(ns + "/" + key, kv.second.text);
    }
  }
  ros::param::set(ns + "/can_interface", std::string("udp://239.255.0.1:30977"));
}

// The node in namespace `name` with the Ethon parameters and `key` set to `value` must exit
// with status 2 and exactly one line naming the parameter: "…: /<name>/<expected>…".
template <typename Value>
void expectRefusedWithOneLine(const std::string& name, const std::string& key, const Value& value,
                              const std::string& expected) {
  loadEthon("/" + name);
  ros::param::set("/" + name + "/" + key, value);
  const NodeRun r = runNode(name);
  EXPECT_EQ(r.exit_code, 2) << key;
  ASSERT_EQ(r.stderr_lines.size(), 1u) << key;
  EXPECT_NE(r.stderr_lines[0].find("kiwi_controller_node: /" + name + "/" + expected), std::string::npos)
      << r.stderr_lines[0];
}

}  // namespace

TEST(NodeStartup, EachBadRobotParameterRefusesStartWithOneLineNamingIt) {
  ros::param::del("/robot_description");
  struct Case {
    std::string key;
    double value;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"robot/wheel_radius", 0, "robot/wheel_radius: must be a finite number > 0 (got 0)"},
      {"robot/max_wheel_speed", -1, "robot/max_wheel_speed: must be a finite number > 0 (got -1)"},
      {"robot/mass", -37, "robot/mass: must be a finite number > 0 (got -37)"},
      {"robot/inertia_z", 0, "robot/inertia_z: must be a finite number > 0 (got 0)"},
      {"robot/friction_coefficient", -0.26, "robot/friction_coefficient: must be a finite number > 0 (got -0.26)"},
      {"robot/friction_safety", 1.5, "robot/friction_safety: must be in (0, 1] (got 1.5)"},
      {"robot/gravity", 0, "robot/gravity: must be a finite number > 0 (got 0)"},
      {"robot/motor/voltage", 0, "robot/motor/voltage: must be a finite number > 0 (got 0)"},
      {"robot/motor/speed_constant", -0.2, "robot/motor/speed_constant: must be a finite number > 0 (got -0.2)"},
      {"robot/motor/armature_resistance", 0, "robot/motor/armature_resistance: must be a finite number > 0 (got 0)"},
      {"robot/motor/gear_ratio", 0, "robot/motor/gear_ratio: must be a finite number > 0 (got 0)"},
      {"robot/motor/current_limit", -6, "robot/motor/current_limit: must be >= 0, 0 = none (got -6)"},
  };
  int k = 0;
  for (const auto& c : cases) expectRefusedWithOneLine("bad_robot_" + std::to_string(k++), c.key, c.value, c.expected);
  // A wrong type and a typo.
  loadEthon("/bad_robot_text");
  ros::param::set("/bad_robot_text/robot/mass", std::string("heavy"));
  NodeRun r = runNode("bad_robot_text");
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.stderr_lines.size(), 1u);
  EXPECT_EQ(r.stderr_lines[0], "kiwi_controller_node: /bad_robot_text/robot/mass: expected a number, got 'heavy'");
  loadEthon("/bad_robot_typo");
  ros::param::set("/bad_robot_typo/robot/mas", 37.0);
  r = runNode("bad_robot_typo");
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.stderr_lines.size(), 1u);
  EXPECT_EQ(r.stderr_lines[0], "kiwi_controller_node: /bad_robot_typo/robot/mas: unknown key");
}

TEST(NodeStartup, EachBadNodeParameterHasItsOwnMessage) {
  ros::param::del("/robot_description");
  struct Case {
    std::string key;
    XmlRpc::XmlRpcValue value;
    std::string expected;
  };
  XmlRpc::XmlRpcValue dup;
  dup[0] = 1;
  dup[1] = 1;
  dup[2] = 3;
  XmlRpc::XmlRpcValue two;
  two[0] = 1;
  two[1] = 2;
  XmlRpc::XmlRpcValue rpm;
  rpm[0] = 0.1;
  rpm[1] = 0.001;
  rpm[2] = 0.001;
  const std::vector<Case> cases = {
      {"drive_profile", XmlRpc::XmlRpcValue(std::string("epos")),
       "drive_profile: must be 'kiwi' (the in-tree amplifier's default PDOs) or 'cia402' (standard objects mapped by "
       "SDO) (got 'epos')"},
      {"drive_velocity_unit_rad_s", rpm,
       "drive_velocity_unit_rad_s[0]: the kiwi profile's 0x60FF is 0.001 rad/s (set the cia402 profile for another "
       "unit) (got 0.1)"},
      {"control_rate_hz", XmlRpc::XmlRpcValue(0.0), "control_rate_hz: must be within 1..2000 Hz (got 0)"},
      {"control_rate_hz", XmlRpc::XmlRpcValue(std::string("fast")), "control_rate_hz: expected a number"},
      {"cmd_vel_timeout_s", XmlRpc::XmlRpcValue(-0.5), "cmd_vel_timeout_s: must be > 0 s (got -0.5)"},
      {"cmd_vel_timeout_s", XmlRpc::XmlRpcValue(0.001),
       "cmd_vel_timeout_s: must be at least two control periods (0.02 s at control_rate_hz 100) (got 0.001)"},
      {"node_ids", dup, "node_ids[1]: 1 used twice"},
      {"node_ids", two, "node_ids: expected 3 entries (got 2)"},
      {"heartbeat_timeout_s", XmlRpc::XmlRpcValue(0.0), "heartbeat_timeout_s: must be within 0.01..10 s (got 0)"},
      {"encoder_counts_per_rev", XmlRpc::XmlRpcValue(0.5), "encoder_counts_per_rev: must be an integer >= 1 (got 0.5)"},
      {"publish_rate_hz", XmlRpc::XmlRpcValue(0.0), "publish_rate_hz: must be within 0.1..1000 Hz (got 0)"},
      {"absurd_command_factor", XmlRpc::XmlRpcValue(0.5), "absurd_command_factor: must be >= 1 (got 0.5)"},
      {"can_interface", XmlRpc::XmlRpcValue(std::string("can0")), "can_interface: "},
      {"can_bitrate_bps", XmlRpc::XmlRpcValue(5.0), "can_bitrate_bps: must be 0 (not checked) or within 10000..1000000 bit/s (got 5)"},
      {"can_bus_load_limit", XmlRpc::XmlRpcValue(0.0), "can_bus_load_limit: must be within 0.05..1 (got 0)"},
      // 1 kHz with the force budget and TPDO2 on every 10th SYNC (the default): 1220.5 bits per
      // cycle, 122.2 % of 1 Mbit/s (docs/can_protocol.md); on every SYNC 1585 bits, 158.7 %.
      {"control_rate_hz", XmlRpc::XmlRpcValue(1000.0),
       "control_rate_hz 1000 Hz on a 1000 kbit/s bus: worst-case load 122.2 % exceeds can_bus_load_limit 80.0 % (at "
       "most 653 Hz fit, kiwi profile)"},
      {"feedback_tpdo2_divider", XmlRpc::XmlRpcValue(0),
       "feedback_tpdo2_divider: must be within 1..240 (CiA 301 transmission type) (got 0)"},
  };
  int k = 0;
  for (const auto& c : cases) expectRefusedWithOneLine("bad_node_" + std::to_string(k++), c.key, c.value, c.expected);
  // Two bad parameters: two lines, one each.
  loadEthon("/bad_node_two");
  ros::param::set("/bad_node_two/control_rate_hz", -5.0);
  ros::param::set("/bad_node_two/publish_rate_hz", -5.0);
  const NodeRun r = runNode("bad_node_two");
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.stderr_lines.size(), 2u);
  EXPECT_EQ(r.stderr_lines[0], "kiwi_controller_node: /bad_node_two/control_rate_hz: must be within 1..2000 Hz (got -5)");
  EXPECT_EQ(r.stderr_lines[1], "kiwi_controller_node: /bad_node_two/publish_rate_hz: must be within 0.1..1000 Hz (got -5)");
}

TEST(NodeStartup, TheInterfacesBitrateIsTheBusLoadChecksOrMustAgreeWithIt) {
  ros::param::del("/robot_description");
  // can_bitrate_bps not set: the interface's 125 kbit/s is checked. 100 Hz with the force
  // budget and TPDO2 on every 10th SYNC is 1220.5 bits per cycle + 30 heartbeats of 65 bits a
  // second: 99.2 % of 125 kbit/s (on every SYNC 1585 bits, 128.4 %, at most 61 Hz).
  expectRefusedWithOneLine("slow_bus", "can_interface", std::string("udp://239.255.0.1:30977?bitrate=125000"),
                           "control_rate_hz 100 Hz on a 125 kbit/s bus: worst-case load 99.2 % exceeds "
                           "can_bus_load_limit 80.0 % (at most 80 Hz fit, kiwi profile)");
  // 600 Hz fits 1 Mbit/s with TPDO2 on every 10th SYNC (73.4 %), not on every SYNC.
  loadEthon("/every_sync");
  ros::param::set("/every_sync/control_rate_hz", 600.0);
  ros::param::set("/every_sync/feedback_tpdo2_divider", 1);
  const NodeRun every = runNode("every_sync");
  EXPECT_EQ(every.exit_code, 2);
  ASSERT_EQ(every.stderr_lines.size(), 1u);
  EXPECT_EQ(every.stderr_lines[0],
            "kiwi_controller_node: /every_sync/control_rate_hz 600 Hz on a 1000 kbit/s bus: worst-case load 95.3 % "
            "exceeds can_bus_load_limit 80.0 % (at most 503 Hz fit, kiwi profile)");
  // Both given and different: one line naming can_bitrate_bps.
  loadEthon("/bitrate_disagrees");
  ros::param::set("/bitrate_disagrees/can_interface", std::string("udp://239.255.0.1:30977?bitrate=500000"));
  ros::param::set("/bitrate_disagrees/can_bitrate_bps", 1000000.0);
  const NodeRun r = runNode("bitrate_disagrees");
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.stderr_lines.size(), 1u);
  EXPECT_EQ(r.stderr_lines[0],
            "kiwi_controller_node: /bitrate_disagrees/can_bitrate_bps: 1000000 bit/s disagrees with can_interface "
            "'udp://239.255.0.1:30977?bitrate=500000' (500000 bit/s): set one of them, or both the same");
}

TEST(NodeStartup, ABitrateTakenFromTheInterfaceIsLoggedSoEvenWhenItIsTheDefault) {
  loadEthon("/interface_rate");
  ros::param::set("/interface_rate/can_interface", std::string("udp://239.255.0.1:30977?bitrate=1000000"));
  const NodeParamsResult r = loadNodeParams(ros::NodeHandle("/interface_rate"));
  ASSERT_TRUE(r.ok()) << r.errors.front();
  EXPECT_DOUBLE_EQ(r.params.can_bitrate_bps, 1e6);
  int from_interface = 0;
  for (const auto& l : r.log_lines) from_interface += l == "/interface_rate/can_bitrate_bps = 1000000 bit/s (from can_interface)";
  EXPECT_EQ(from_interface, 1);
  // Without the option nothing is said to come from the interface.
  ros::param::set("/interface_rate/can_interface", std::string("udp://239.255.0.1:30977"));
  const NodeParamsResult plain = loadNodeParams(ros::NodeHandle("/interface_rate"));
  ASSERT_TRUE(plain.ok());
  for (const auto& l : plain.log_lines) EXPECT_EQ(l.find("(from can_interface)"), std::string::npos) << l;
}

TEST(NodeStartup, AParameterUnderItsOldNameIsRefusedWithTheNewName) {
  ros::param::del("/robot_description");
  // An old launch file must not run on the default in silence: each old name, set to a
  // value that would be valid, refuses the start with one line naming both.
  const std::vector<std::pair<std::string, std::string>> renamed = {
      {"control_rate", "control_rate_hz"},         {"cmd_vel_timeout", "cmd_vel_timeout_s"},
      {"tracking_tolerance", "tracking_tolerance_mps"}, {"heartbeat_timeout", "heartbeat_timeout_s"},
      {"fault_reset_retry", "fault_reset_retry_s"}, {"publish_rate", "publish_rate_hz"},
      {"limits_publish_rate", "limits_publish_rate_hz"}, {"phase_space_rate", "phase_space_rate_hz"},
  };
  int k = 0;
  for (const auto& r : renamed) {
    const std::string name = "old_name_" + std::to_string(k++);
    expectRefusedWithOneLine(name, r.first, XmlRpc::XmlRpcValue(0.2),
                             r.first + ": renamed to /" + name + "/" + r.second +
                                 " (the unit is in the name now); set that instead");
  }
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "kiwi_node_params_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}

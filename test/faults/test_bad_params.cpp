// Bad input at start-up (docs/faults.md "Bad parameters"): every field of the robot YAML
// (config/ethon.yaml, flattened — the list of fields is the file itself) and every numeric
// field the node reads from the URDF (config/ethon.urdf, kUrdfFields below) is set in turn to
// each bad value: negative, zero, NaN, a wrong type, missing. Each case where the value is
// not legal must make the node binary exit with status 2 and exactly one stderr line naming
// the field; the few legal ones (kLegal, with the reason) must be accepted by the same
// parsing the node uses. The table is printed.
#include "support/files.hpp"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/node/controller_params.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <future>
#include <map>
#include <set>
#include <sstream>

using namespace kiwi_controller;

using kiwi_test::readFile;

namespace {

const std::string kSource = KIWI_SOURCE_DIR;
const char* const kBad[] = {"negative", "zero", "nan", "wrong type", "missing"};
const std::vector<std::string> kJoints = {"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"};

FlatConfig robotSection(const std::string& path) {
  FlatConfig flat, robot;
  EXPECT_EQ(loadYamlFlatConfig(path, flat), "");
  for (const auto& kv : flat)
    if (kv.first.compare(0, 6, "robot.") == 0) robot.insert(kv);
  return robot;
}

// (field, bad value) pairs that are legal values, and why.
const std::map<std::pair<std::string, std::string>, const char*> kLegal = {
    {{"robot.layout", "missing"}, "default kiwi (base_radius and first_wheel_angle_deg give the layout)"},
    {{"robot.first_wheel_angle_deg", "negative"}, "any angle places wheel 1"},
    {{"robot.first_wheel_angle_deg", "zero"}, "any angle places wheel 1"},
    {{"robot.first_wheel_angle_deg", "missing"}, "default 90"},
    {{"robot.cog[0]", "negative"}, "CoG offset may point anywhere inside the support polygon"},
    {{"robot.cog[0]", "zero"}, "centred CoG"},
    {{"robot.cog[1]", "negative"}, "CoG offset may point anywhere inside the support polygon"},
    {{"robot.cog[1]", "zero"}, "centred CoG"},
    {{"robot.cog[2]", "zero"}, "CoG on the floor: h = 0 (the thesis's reference case)"},
    {{"robot.friction_safety", "missing"}, "default 0.58"},
    {{"robot.gravity", "missing"}, "default 9.81"},
    {{"robot.motor.gear_ratio", "missing"}, "default 1"},
    {{"robot.motor.current_limit", "zero"}, "0 = no current limit"},
    {{"robot.motor.current_limit", "missing"}, "default 0 = none"},
    {{"robot.motor.rated_torque", "zero"}, "0 = speed_constant x current_limit"},
    {{"robot.motor.rated_torque", "missing"}, "default 0 = speed_constant x current_limit"},
    // URDF
    {{"urdf inertial origin x", "negative"}, "CoG offset"},
    {{"urdf inertial origin x", "zero"}, "centred CoG"},
    {{"urdf inertial origin y", "negative"}, "CoG offset"},
    {{"urdf inertial origin y", "zero"}, "centred CoG"},
    {{"urdf inertial origin z", "zero"}, "CoG on the floor"},
    {{"urdf wheel_1_joint origin z", "zero"}, "the contact point is on the floor, as in the file"},
    {{"urdf wheel_2_joint origin z", "zero"}, "the contact point is on the floor, as in the file"},
    {{"urdf wheel_3_joint origin z", "zero"}, "the contact point is on the floor, as in the file"},
    {{"urdf wheel_1_joint axis z", "zero"}, "horizontal spin axis, as in the file"},
    {{"urdf wheel_2_joint axis z", "zero"}, "horizontal spin axis, as in the file"},
    {{"urdf wheel_3_joint axis z", "zero"}, "horizontal spin axis, as in the file"},
    {{"urdf inertia ixx", "negative"}, "only izz (about the vertical) is used; rpy = 0"},
    {{"urdf inertia ixx", "zero"}, "only izz is used"},
    {{"urdf inertia iyy", "negative"}, "only izz is used"},
    {{"urdf inertia iyy", "zero"}, "only izz is used"},
    {{"urdf inertia ixy", "negative"}, "off-diagonal, not used with rpy = 0"},
    {{"urdf inertia ixy", "zero"}, "as in the file"},
    {{"urdf inertia ixz", "negative"}, "off-diagonal, not used with rpy = 0"},
    {{"urdf inertia ixz", "zero"}, "as in the file"},
    {{"urdf inertia iyz", "negative"}, "off-diagonal, not used with rpy = 0"},
    {{"urdf inertia iyz", "zero"}, "as in the file"},
};

// Defects found by this test are listed here until fixed, so that the table stays complete
// and a fix shows up as "refused but listed as a defect" (then delete the entry). The ten
// wheel-radius cases it found (a cylinder radius urdfdom cannot parse, wheel 1's negative
// radius) are fixed in src/node/controller_urdf.cpp.
const std::set<std::pair<std::string, std::string>> kKnownDefects = {};

// A wheel's contact point x, y and its spin axis x, y, z are coordinates: a negative or zero
// one is another wheel position or direction, legal unless the layout degenerates (coincident
// wheels, singular kinematics, the CoG outside the support polygon), which is refused with
// one line. Either outcome is correct for these; which one happened is in the table.
// (A tilted axis, z != 0, is accepted: the drive direction axis x z is horizontal anyway.)
bool geometric(const std::string& field, const std::string& bad) {
  if (bad != "negative" && bad != "zero") return false;
  if (field.rfind("urdf wheel_", 0) != 0) return false;
  return field.find(" origin x") != std::string::npos || field.find(" origin y") != std::string::npos ||
         field.find(" axis ") != std::string::npos;
}

// The URDF's numeric fields the node reads: an anchor that is unique in config/ethon.urdf,
// the attribute after it, the component of that attribute, and the element a refusal must name.
struct UrdfField {
  std::string name, anchor, attribute;
  int component;
  std::string names;  // what the one line must contain
  std::string also;   // a second anchor whose attribute gets the same edit ("" = none)
  std::string element = "base_link";  // the link or joint urdfdom names when it cannot parse the value
};
std::vector<UrdfField> urdfFields() {
  std::vector<UrdfField> f = {
      {"urdf mass", "<mass", "value", 0, "link base_link <inertial> mass", ""},
      {"urdf inertial origin x", "<inertial>", "xyz", 0, "link base_link <inertial>", ""},
      {"urdf inertial origin y", "<inertial>", "xyz", 1, "link base_link <inertial>", ""},
      {"urdf inertial origin z", "<inertial>", "xyz", 2, "link base_link <inertial>", ""},
  };
  for (const char* i : {"ixx", "iyy", "izz", "ixy", "ixz", "iyz"})
    f.push_back({std::string("urdf inertia ") + i, "<inertia", i, 0, "link base_link <inertial> inertia", ""});
  for (int w = 1; w <= 3; ++w) {
    const std::string joint = "wheel_" + std::to_string(w) + "_joint";
    const std::string anchor = "<joint name=\"" + joint + "\"";
    for (int c = 0; c < 3; ++c) {
      const std::string axis(1, "xyz"[c]);
      f.push_back({"urdf " + joint + " origin " + axis, anchor, "xyz", c, "joint " + joint, "", joint});
      f.push_back({"urdf " + joint + " axis " + axis, anchor + "|<axis", "xyz", c, "joint " + joint, "", joint});
    }
    // The wheel link's cylinder radius: visual and collision geometry both carry it.
    f.push_back({"urdf wheel_" + std::to_string(w) + " radius", "<link name=\"wheel_" + std::to_string(w) + "\"",
                 "radius", 0, "wheel_" + std::to_string(w), "", "wheel_" + std::to_string(w)});
    f.back().also = f.back().anchor + "|<collision";
  }
  return f;
}

// Replaces component `c` of attribute `attr` after `anchor` (an anchor "A|B": B after A) with
// `value`; "missing" removes the component (or the attribute when it has one component).
bool editUrdf(std::string& xml, const UrdfField& f, const std::string& bad) {
  std::size_t at = 0;
  std::stringstream anchors(f.anchor);
  std::string a;
  while (std::getline(anchors, a, '|')) {
    at = xml.find(a, at);
    if (at == std::string::npos) return false;
  }
  const std::string key = f.attribute + "=\"";
  const std::size_t begin = xml.find(key, at);
  if (begin == std::string::npos) return false;
  const std::size_t vbegin = begin + key.size(), vend = xml.find('"', vbegin);
  std::vector<std::string> parts;
  std::stringstream in(xml.substr(vbegin, vend - vbegin));
  for (std::string p; in >> p;) parts.push_back(p);
  if (f.component >= static_cast<int>(parts.size())) return false;
  const double v = std::stod(parts[f.component]);
  if (bad == "missing") {
    parts.erase(parts.begin() + f.component);
    if (parts.empty()) {  // the whole attribute
      xml.erase(begin, vend + 1 - begin);
      return true;
    }
  } else if (bad == "negative") {
    char b[32];
    std::snprintf(b, sizeof b, "%.17g", v == 0.0 ? -1.0 : -std::abs(v));
    parts[f.component] = b;
  } else {
    parts[f.component] = bad == "zero" ? "0" : bad == "nan" ? "nan" : "abc";
  }
  std::string joined;
  for (const auto& p : parts) joined += (joined.empty() ? "" : " ") + p;
  xml.replace(vbegin, vend - vbegin, joined);
  return true;
}

// Applies a bad value to a flat YAML key ("robot.cog[2]" = an element of a list).
bool editYaml(FlatConfig& flat, const std::string& field, const std::string& bad) {
  const std::size_t bracket = field.find('[');
  const std::string key = field.substr(0, bracket);
  auto it = flat.find(key);
  if (it == flat.end()) return false;
  std::string* slot = &it->second.text;
  if (bracket != std::string::npos) {
    const int i = std::stoi(field.substr(bracket + 1));
    if (bad == "missing") {
      it->second.items.erase(it->second.items.begin() + i);
      return true;
    }
    slot = &it->second.items[i];
  } else if (bad == "missing") {
    flat.erase(it);
    return true;
  }
  char* end = nullptr;
  const double v = std::strtod(slot->c_str(), &end);
  const bool numeric = end != slot->c_str() && *end == '\0';
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", !numeric || v == 0.0 ? -1.0 : -std::abs(v));
  *slot = bad == "negative" ? b : bad == "zero" ? "0" : bad == "nan" ? ".nan" : "abc";
  return true;
}

// FlatConfig → rosparams under `ns` (numbers as doubles, lists as lists).
void setParams(const std::string& ns, const FlatConfig& flat) {
  auto toValue = [](const std::string& text) {
    if (text == ".nan") return XmlRpc::XmlRpcValue(std::nan(""));
    char* end = nullptr;
    const double d = std::strtod(text.c_str(), &end);
    if (end != text.c_str() && *end == '\0') return XmlRpc::XmlRpcValue(d);
    if (text == "true" || text == "false") return XmlRpc::XmlRpcValue(text == "true");
    return XmlRpc::XmlRpcValue(text);
  };
  for (const auto& kv : flat) {
    std::string key = kv.first;
    for (char& c : key)
      if (c == '.') c = '/';
    if (kv.second.kind == ConfigValue::Kind::kList) {
      XmlRpc::XmlRpcValue list;
      list.setSize(static_cast<int>(kv.second.items.size()));
      for (std::size_t i = 0; i < kv.second.items.size(); ++i) list[static_cast<int>(i)] = toValue(kv.second.items[i]);
      ros::param::set(ns + "/" + key, list);
    } else {
      ros::param::set(ns + "/" + key, toValue(kv.second.text));
    }
  }
}

struct Case {
  std::string field, bad, ns, names, element;
  bool urdf;
  std::string urdf_xml;
  FlatConfig yaml;
};

struct NodeRun {
  int exit_code;
  std::vector<std::string> lines;
};

NodeRun runNode(const std::string& ns) {
  const std::string file = "/tmp/kiwi_bad_params_" + ns.substr(1) + ".err";
  const std::string command = "timeout 20 " + std::string(KIWI_NODE_BIN) + " __ns:=" + ns +
                              " __name:=kiwi_controller > /dev/null 2> " + file;
  const int status = std::system(command.c_str());
  NodeRun r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, {}};
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) r.lines.push_back(line);
  std::remove(file.c_str());
  return r;
}

}  // namespace

TEST(BadParameters, EveryFieldEveryBadValueRefusedWithOneLineOrLegal) {
  const FlatConfig ethon = robotSection(kSource + "/config/ethon.yaml");
  const FlatConfig controller_robot = robotSection(kSource + "/config/controller.yaml");
  FlatConfig node_params;
  ASSERT_EQ(loadYamlFlatConfig(kSource + "/config/controller.yaml", node_params), "");
  for (auto it = node_params.begin(); it != node_params.end();)
    it = it->first.compare(0, 6, "robot.") == 0 ? node_params.erase(it) : std::next(it);
  node_params["can_interface"].text = "udp://239.255.0.1:33105";
  const std::string urdf = readFile(kSource + "/config/ethon.urdf");

  // The list of fields: every key of the robot YAML (list elements one by one), then the URDF's.
  std::vector<std::string> yaml_fields;
  for (const auto& kv : ethon) {
    if (kv.second.kind == ConfigValue::Kind::kList)
      for (std::size_t i = 0; i < kv.second.items.size(); ++i) yaml_fields.push_back(kv.first + "[" + std::to_string(i) + "]");
    else
      yaml_fields.push_back(kv.first);
  }
  ASSERT_GE(yaml_fields.size(), 17u) << "config/ethon.yaml lost fields";

  std::vector<Case> cases;
  int n = 0;
  for (const auto& field : yaml_fields)
    for (const char* bad : kBad) {
      Case c{field, bad, "/badp" + std::to_string(n++), "", "", false, "", ethon};
      ASSERT_TRUE(editYaml(c.yaml, field, bad)) << field;
      std::string path = field.substr(0, field.find('['));
      for (char& ch : path)
        if (ch == '.') ch = '/';
      c.names = path;  // e.g. robot/motor/voltage
      cases.push_back(c);
    }
  for (const UrdfField& f : urdfFields())
    for (const char* bad : kBad) {
      Case c{f.name, bad, "/badp" + std::to_string(n++), f.names, f.element, true, urdf, controller_robot};
      ASSERT_TRUE(editUrdf(c.urdf_xml, f, bad)) << f.name;
      if (!f.also.empty()) {
        UrdfField second = f;
        second.anchor = f.also;
        ASSERT_TRUE(editUrdf(c.urdf_xml, second, bad)) << f.name << " (collision)";
      }
      cases.push_back(c);
    }

  int refused = 0, legal = 0, defects = 0, unnamed = 0;
  std::vector<std::future<void>> running;
  std::mutex mutex;
  std::vector<std::string> table;
  // What the node's own parsing says (the same functions the node calls, in process).
  auto coreError = [&](const Case& c) {
    if (c.urdf) {
      const RobotParamsResult r =
          mergeRobotParams(c.urdf_xml, c.yaml, c.ns + "/kiwi_controller/robot", kJoints, "base_link");
      return r.ok() ? buildRobotModel(r.params).error : r.error;
    }
    const RobotConfigResult y = parseRobotConfig(c.yaml);
    return y.ok() ? buildRobotModel(y.params).error : y.error;
  };
  int urdf_parser_lines = 0;
  auto check = [&](const Case& c) {
    const auto legal_it = kLegal.find({c.field, c.bad});
    const std::string error = coreError(c);
    const bool either = geometric(c.field, c.bad);
    const bool defect = kKnownDefects.count({c.field, c.bad}) > 0;
    if (defect) {
      std::lock_guard<std::mutex> l(mutex);
      EXPECT_EQ(error, "") << c.field << " = " << c.bad << " is refused now: remove it from kKnownDefects";
      ++defects;
      table.push_back("| " + c.field + " | " + c.bad + " | **DEFECT: accepted** (controller_urdf.cpp) |");
      return;
    }
    if (error.empty()) {
      // Accepted (the node would start and drive the bus, so it is not run): must be a
      // value the table lists as legal.
      std::lock_guard<std::mutex> l(mutex);
      EXPECT_TRUE(legal_it != kLegal.end() || either) << c.field << " = " << c.bad << " is accepted but not in the legal table";
      ++legal;
      table.push_back("| " + c.field + " | " + c.bad + " | accepted: " +
                      (legal_it != kLegal.end() ? legal_it->second : either ? "another valid layout" : "NOT IN THE TABLE") + " |");
      return;
    }
    const NodeRun r = runNode(c.ns);
    std::lock_guard<std::mutex> l(mutex);
    ++refused;
    EXPECT_EQ(legal_it, kLegal.end()) << c.field << " = " << c.bad << " is refused but listed as legal: " << error;
    EXPECT_EQ(r.exit_code, 2) << c.field << " = " << c.bad;
    // The node's own refusal: exactly one line, naming the field. urdfdom reports a value it
    // cannot parse itself, through console_bridge, before the node's line ("Error: ...",
    // "at line ..."): counted and shown in the table, the node's line must still be one.
    std::vector<std::string> own;
    std::string parser, parser_text;
    for (const auto& line : r.lines) {
      if (line.rfind("kiwi_controller_node: ", 0) == 0) own.push_back(line);
      else {
        EXPECT_TRUE(c.urdf && (line.rfind("Error:", 0) == 0 || line.rfind("         at line", 0) == 0))
            << c.field << " = " << c.bad << ": unexpected stderr line '" << line << "'";
        ++urdf_parser_lines;
        if (parser.empty()) parser = line;
        parser_text += line + "\n";
      }
    }
    ASSERT_EQ(own.size(), 1u) << c.field << " = " << c.bad;
    std::string note;
    if (own[0].find("robot_description: not a valid URDF") != std::string::npos) {
      // A value urdfdom cannot parse: the node's one line carries urdfdom's reason, which
      // names the link or joint (urdfdom's own lines are captured, not printed).
      EXPECT_NE(own[0].find("[" + c.element + "]"), std::string::npos)
          << c.field << " = " << c.bad << ": the line does not name " << c.element << ": " << own[0];
      ++unnamed;
      note = " (urdfdom's reason)";
    } else if (either) {
      // Another layout that degenerates: the line names the consequence (coincident
      // wheels, singular kinematics, the CoG outside the support polygon) in robot_description.
      // (or the wheel: "robot/wheels[2]: contact point coincides with wheel 2").
      EXPECT_TRUE(own[0].find("robot_description") != std::string::npos ||
                  own[0].find("robot/wheels[") != std::string::npos)
          << c.field << " = " << c.bad << ": " << own[0];
    } else {
      EXPECT_NE(own[0].find(c.names), std::string::npos) << c.field << " = " << c.bad << ": " << own[0];
    }
    table.push_back("| " + c.field + " | " + c.bad + " | `" + own[0] + "`" +
                    (parser.empty() ? "" : " (after urdfdom's `" + parser + "`)") + note + " |");
  };
  // Parameters first (the master is single-threaded), then the node runs four at a time.
  for (const Case& c : cases) {
    setParams(c.ns + "/kiwi_controller", node_params);
    setParams(c.ns + "/kiwi_controller", c.yaml);
    if (c.urdf) ros::param::set(c.ns + "/robot_description", c.urdf_xml);
  }
  for (const Case& c : cases) {
    running.push_back(std::async(std::launch::async, check, std::cref(c)));
    if (running.size() == 4) {
      for (auto& f : running) f.get();
      running.clear();
    }
  }
  for (auto& f : running) f.get();
  std::sort(table.begin(), table.end());
  std::printf("| field | bad value | result |\n|---|---|---|\n");
  for (const auto& row : table) std::printf("%s\n", row.c_str());
  std::printf("%zu cases: %d refused with one line (%d of them with urdfdom's reason), %d legal, %d accepted "
              "(defects); %d extra stderr lines from urdfdom\n",
              cases.size(), refused, unnamed, legal, defects, urdf_parser_lines);
  EXPECT_EQ(refused + legal + defects, static_cast<int>(cases.size()));
  EXPECT_EQ(urdf_parser_lines, 0) << "urdfdom printed lines of its own besides the node's one line";
  for (const auto& kv : kLegal) {
    bool used = false;
    for (const Case& c : cases) used |= c.field == kv.first.first && c.bad == kv.first.second;
    EXPECT_TRUE(used) << kv.first.first << " = " << kv.first.second << ": a legal entry matches no case";
  }
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "kiwi_bad_params_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}

// kiwi_design report --urdf: the report per joint configuration of a URDF's moving joints
// (the whole robot's mass, CoG and I_z from core/mass_properties.hpp replace the YAML's).
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/mass_properties.hpp"
#include "kiwi_controller/design/design_commands.hpp"
#include "kiwi_controller/common/json_writer.hpp"
#include "kiwi_controller/urdf_model/urdf_tree.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

namespace kiwi_controller {

namespace {

std::string joinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

double parseNumber(const std::string& text, const std::string& where) {
  errno = 0;
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (text.empty() || end == text.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(x))
    throw cli::UsageError{where + ": '" + text + "' is not a finite number"};
  return x;
}

int jointIndex(const KinematicTree& tree, const std::string& name, const std::string& where) {
  const auto it = std::find(tree.joint_names.begin(), tree.joint_names.end(), name);
  if (it == tree.joint_names.end())
    throw cli::UsageError{where + ": unknown joint '" + name + "' (the URDF's moving joints: " +
                          joinNames(tree.joint_names) + ")"};
  return static_cast<int>(it - tree.joint_names.begin());
}

}  // namespace

double tipOverBrakingDecel(const RobotModel& model) {
  HalfSpaceSet set;
  AccelerationSets sets;
  sets.slip = false;
  sets.torque = false;
  const AccelerationRows rows = buildAccelerationSpace(model, Twist::Zero(), model.params.usableFriction(), sets, set);
  return castRay(set, Eigen::Vector3d(-1.0, 0.0, 0.0), rows.tip_begin, rows.tip_end).scale;
}

std::vector<JointConfiguration> jointConfigurations(const KinematicTree& tree, const std::vector<std::string>& joints,
                                                    const std::string& sweep) {
  std::vector<double> q(tree.joint_names.size(), 0.0);
  std::vector<int> fixed;
  for (const std::string& item : joints) {
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) throw cli::UsageError{"--joint: expected NAME=VALUE, got '" + item + "'"};
    const std::string name = item.substr(0, eq);
    const int index = jointIndex(tree, name, "--joint");
    if (std::find(fixed.begin(), fixed.end(), index) != fixed.end())
      throw cli::UsageError{"--joint: " + name + " given twice"};
    fixed.push_back(index);
    q[index] = parseNumber(item.substr(eq + 1), "--joint " + name);
  }
  std::vector<JointConfiguration> out;
  if (sweep.empty()) {
    out.push_back({q});
    return out;
  }
  std::vector<std::string> parts;
  std::stringstream in(sweep);
  for (std::string part; std::getline(in, part, ':');) parts.push_back(part);
  if (parts.size() != 4) throw cli::UsageError{"--sweep-joint: expected NAME:FROM:TO:STEPS, got '" + sweep + "'"};
  const int index = jointIndex(tree, parts[0], "--sweep-joint");
  if (std::find(fixed.begin(), fixed.end(), index) != fixed.end())
    throw cli::UsageError{"--sweep-joint: " + parts[0] + " is also given by --joint"};
  const double from = parseNumber(parts[1], "--sweep-joint FROM");
  const double to = parseNumber(parts[2], "--sweep-joint TO");
  const double steps = parseNumber(parts[3], "--sweep-joint STEPS");
  if (steps < 2 || steps != std::floor(steps) || steps > 10000)
    throw cli::UsageError{"--sweep-joint STEPS: must be an integer from 2 to 10000 (got " + parts[3] + ")"};
  const int n = static_cast<int>(steps);
  for (int i = 0; i < n; ++i) {
    q[index] = i + 1 == n ? to : from + (to - from) * i / (n - 1);
    out.push_back({q});
  }
  return out;
}

namespace cli {

int runReportUrdf(Arguments& args) {
  args.rejectUnknown({"--config", "--v0", "--urdf", "--joint", "--sweep-joint"});
  const std::string config_path = args.text("--config");
  const FlatConfig flat = loadFlatConfig(config_path);
  (void)modelFromFlatConfig(flat, config_path);  // the YAML's own errors first
  const RobotParams base = parseRobotConfig(flat).params;
  const double v0 = args.has("--v0") ? args.numbers("--v0", 1)[0] : 1.0;
  if (v0 < 0.0) throw UsageError{"--v0: must be >= 0"};
  const std::string urdf_path = args.text("--urdf");
  std::ifstream file(urdf_path, std::ios::binary);
  if (!file) throw UsageError{"--urdf " + urdf_path + ": cannot read"};
  const std::string xml((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  const UrdfTreeResult parsed = kinematicTreeFromUrdf(xml);
  if (!parsed.ok()) throw UsageError{"--urdf " + urdf_path + ": " + parsed.error};
  const KinematicTree& tree = parsed.tree;
  std::vector<std::string> joints;
  if (args.has("--joint")) joints = args.texts("--joint");  // every value of every --joint
  const std::string sweep = args.has("--sweep-joint") ? args.text("--sweep-joint") : std::string();
  const std::vector<JointConfiguration> configurations = jointConfigurations(tree, joints, sweep);

  MassPropertiesWorkspace workspace(tree);
  std::vector<JsonObject> rows;
  for (const JointConfiguration& c : configurations) {
    RigidBody whole;
    computeMassProperties(tree, c.q, workspace, whole);
    const RobotModelResult built = buildRobotModel(applyMassProperties(base, whole));
    if (!built.ok()) throw UsageError{"--urdf " + urdf_path + " at this configuration: " + built.error};
    JsonObject positions;
    for (std::size_t j = 0; j < tree.joint_names.size(); ++j) positions.number(tree.joint_names[j], c.q[j]);
    JsonObject row;
    row.object("joints", positions)
        .number("mass", whole.mass_kg)
        .numbers("cog", {whole.com_m.x(), whole.com_m.y(), whole.com_m.z()})
        .number("inertia_z", whole.inertia_about_com_kgm2(2, 2))
        .number("tip_over_braking_decel", tipOverBrakingDecel(built.model));
    for (const auto& [key, value] : reportValues(built.model, v0)) row.number(key, value);
    rows.push_back(row);
  }
  JsonObject out;
  out.text("config", config_path).text("urdf", urdf_path).objects("configurations", rows);
  std::cout << out.str() << "\n";
  return 0;
}

}  // namespace cli
}  // namespace kiwi_controller

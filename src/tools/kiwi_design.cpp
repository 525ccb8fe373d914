// kiwi_design: the robot-design tool (thesis §5.2, without MATLAB). Reads a robot YAML and
// prints JSON on stdout; bad input → exit 2 and one line on stderr.
#include "kiwi_controller/core/design_metrics.hpp"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/tools/json_writer.hpp"
#include "kiwi_controller/tools/yaml_config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string>
#include <vector>

namespace kc = kiwi_controller;

namespace {

constexpr int kExitUsage = 2;

const char* const kUsage =
    "usage: kiwi_design reserves --config FILE --velocity VX VY WZ --accel AX AY ALPHA [--dt S]\n"
    "       kiwi_design report   --config FILE [--v0 V]\n"
    "  reserves: λ of the body twist VX VY WZ [m/s, m/s, rad/s]; σ_slip, σ_torque, σ_tip of the\n"
    "            requested twist rate AX AY ALPHA [m/s², m/s², rad/s²] at that twist; and one\n"
    "            limiter step of length dt (default 0.01 s) towards twist + rate·dt.\n"
    "  report:   Ψ of the velocity and slip spaces, extreme accelerations of the ξ = 0\n"
    "            section at rest, braking distance from V (default 1 m/s), climbing angle,\n"
    "            Thesis 1 marginal distance.\n"
    "  JSON numbers are SI; null means unbounded.\n";

struct UsageError {
  std::string message;
};

// Options: --name followed by its values.
class Arguments {
 public:
  Arguments(int argc, char** argv, int first) {
    for (int i = first; i < argc; ++i) {
      const std::string word = argv[i];
      if (word.rfind("--", 0) != 0) throw UsageError{"unexpected argument '" + word + "'"};
      std::vector<std::string>& values = options_[word];
      while (i + 1 < argc && !isOption(argv[i + 1])) values.push_back(argv[++i]);
    }
  }
  bool has(const std::string& name) const { return options_.count(name) != 0; }
  std::string text(const std::string& name) {
    const std::vector<std::string>& values = get(name, 1);
    return values[0];
  }
  std::vector<double> numbers(const std::string& name, std::size_t count) {
    const std::vector<std::string>& values = get(name, count);
    std::vector<double> out;
    for (const std::string& v : values) {
      errno = 0;
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(x))
        throw UsageError{name + ": '" + v + "' is not a finite number"};
      out.push_back(x);
    }
    return out;
  }
  void rejectUnknown(const std::vector<std::string>& allowed) const {
    for (const auto& kv : options_) {
      bool known = false;
      for (const auto& a : allowed) known |= kv.first == a;
      if (!known) throw UsageError{"unknown option " + kv.first};
    }
  }

 private:
  static bool isOption(const char* word) {
    // "--x" is an option; "-1.5" is a number.
    return word[0] == '-' && word[1] == '-';
  }
  const std::vector<std::string>& get(const std::string& name, std::size_t count) {
    auto it = options_.find(name);
    if (it == options_.end()) throw UsageError{"missing " + name};
    if (it->second.size() != count)
      throw UsageError{name + ": expected " + std::to_string(count) + " value" + (count > 1 ? "s" : "") +
                       ", got " + std::to_string(it->second.size())};
    return it->second;
  }
  std::map<std::string, std::vector<std::string>> options_;
};

kc::RobotModel loadModel(Arguments& args) {
  const std::string path = args.text("--config");
  kc::FlatConfig flat;
  std::string error = kc::loadYamlFlatConfig(path, flat);
  if (!error.empty()) throw UsageError{error};
  const kc::RobotConfigResult config = kc::parseRobotConfig(flat);
  if (!config.ok()) throw UsageError{path + ": " + config.error};
  kc::RobotModelResult built = kc::buildRobotModel(config.params);
  if (!built.ok()) throw UsageError{path + ": " + built.error};
  if (!built.model.has_dynamics)
    throw UsageError{path + ": acceleration limits need exactly three wheels (got " +
                     std::to_string(built.model.wheel_count) + ")"};
  return built.model;
}

std::vector<double> toVector(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

kc::JsonObject bindingJson(const kc::ConstraintTag& tag) {
  kc::JsonObject o;
  o.text("constraint", kc::constraintName(tag.kind));
  o.number("wheel", tag.wheel >= 0 ? tag.wheel + 1.0 : NAN);
  return o;
}

int runReserves(Arguments& args) {
  args.rejectUnknown({"--config", "--velocity", "--accel", "--dt"});
  const kc::RobotModel model = loadModel(args);
  const std::vector<double> v = args.numbers("--velocity", 3);
  const std::vector<double> a = args.numbers("--accel", 3);
  const double dt = args.has("--dt") ? args.numbers("--dt", 1)[0] : 0.01;
  if (!(dt > 0.0)) throw UsageError{"--dt: must be > 0"};
  const kc::Twist twist(v[0], v[1], v[2]);
  const kc::Twist rate(a[0], a[1], a[2]);

  kc::LimiterWorkspace workspace(model);
  const kc::RayResult velocity = kc::castRay(workspace.velocity_space, twist);
  const kc::AccelerationRows rows = kc::buildAccelerationSpace(
      model, twist, model.params.usableFriction(), kc::AccelerationSets{}, workspace.acceleration_space);
  const kc::HalfSpaceSet& accel = workspace.acceleration_space;
  const kc::RayResult slip = kc::castRay(accel, rate, rows.slip_begin, rows.slip_end);
  const kc::RayResult tip = kc::castRay(accel, rate, rows.tip_begin, rows.tip_end);
  const kc::RayResult torque = kc::castRay(accel, rate, rows.torque_begin, rows.torque_end);
  const kc::RayResult all = kc::castRay(accel, rate);

  kc::LimiterInput input;
  input.measured_twist = twist;
  input.requested_twist = twist + rate * dt;
  input.dt_s = dt;
  kc::LimiterOutput step;
  kc::limiterStep(model, input, workspace, step);
  kc::WheelVector rim_speeds;
  kc::inverseKinematics(model, twist, rim_speeds);

  kc::JsonObject out;
  out.number("lambda", velocity.scale)
      .number("sigma_slip", slip.scale)
      .number("sigma_torque", torque.scale)
      .number("sigma_tip", tip.scale)
      .number("sigma", std::min({slip.scale, torque.scale, tip.scale}))
      .numbers("wheel_speeds", toVector(rim_speeds))
      .numbers("limited_accel", toVector(step.limited_accel))
      .numbers("limited_velocity", toVector(step.limited_twist))
      .number("sigma_slip_thesis", kc::thesisFrictionReserve(model, rate, model.params.usableFriction()))
      .boolean("zero_accel_feasible", step.reserves.zero_accel_feasible)
      .boolean("projected", step.projected)
      .object("velocity_binding",
              bindingJson(velocity.binding_row >= 0 ? workspace.velocity_space.tag[velocity.binding_row]
                                                    : kc::ConstraintTag{}))
      .object("acceleration_binding",
              bindingJson(all.binding_row >= 0 ? accel.tag[all.binding_row] : kc::ConstraintTag{}))
      .number("dt", dt);
  std::cout << out.str() << "\n";
  return 0;
}

int runReport(Arguments& args) {
  args.rejectUnknown({"--config", "--v0"});
  const kc::RobotModel model = loadModel(args);
  const double v0 = args.has("--v0") ? args.numbers("--v0", 1)[0] : 1.0;
  if (v0 < 0.0) throw UsageError{"--v0: must be >= 0"};
  const kc::DesignReport r = kc::designReport(model, v0);
  kc::JsonObject out;
  out.number("psi_velocity", r.psi_velocity)
      .number("psi_acceleration_slip", r.psi_acceleration_slip)
      .number("accel_min", r.accel.min_mps2)
      .number("accel_min_dir_deg", r.accel.min_direction_deg)
      .number("accel_max", r.accel.max_mps2)
      .number("accel_max_dir_deg", r.accel.max_direction_deg)
      .number("braking_distance", r.braking_distance_m)
      .number("v0", v0)
      .number("climb_angle_deg", r.climb_angle_deg)
      .number("circular_path_marginal_distance", r.circular_path_marginal_distance_m)
      .number("travel_time_ratio_1m", r.travel_time_ratio_1m > 0.0 ? r.travel_time_ratio_1m : NAN)
      .number("velocity_angular_scale", r.velocity_angular_scale_m)
      .number("acceleration_angular_scale", r.acceleration_angular_scale_m)
      .number("velocity_space_volume", r.velocity_volume)
      .number("velocity_space_area", r.velocity_area)
      .number("slip_space_volume", r.slip_volume)
      .number("slip_space_area", r.slip_area)
      .number("usable_friction", model.params.usableFriction());
  std::cout << out.str() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cerr << kUsage;
    return argc < 2 ? kExitUsage : 0;
  }
  const std::string command = argv[1];
  try {
    Arguments args(argc, argv, 2);
    if (command == "reserves") return runReserves(args);
    if (command == "report") return runReport(args);
    throw UsageError{"unknown command '" + command + "' (reserves, report)"};
  } catch (const UsageError& e) {
    std::cerr << "kiwi_design: " << e.message << "\n";
    return kExitUsage;
  }
}

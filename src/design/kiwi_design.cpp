// kiwi_design: the robot-design tool (thesis §5.2, without MATLAB). Reads a robot YAML and
// prints JSON on stdout; bad input → exit 2 and one line on stderr.
#include "kiwi_controller/core/design_metrics.hpp"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/common/cli_arguments.hpp"
#include "kiwi_controller/design/design_commands.hpp"
#include "kiwi_controller/common/json_writer.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"
#include "kiwi_controller/common/cli_help.hpp"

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

using kc::cli::Arguments;
using kc::cli::UsageError;
using kc::cli::kExitUsage;
using kc::cli::loadModel;

// Each subcommand: its options and what it does. `kiwi_design --help`
// shows them all, `kiwi_design COMMAND --help` that one.
struct Command {
  const char* name;
  const char* options;
  const char* description;
};
const Command kCommands[] = {
    {"reserves", "--config FILE --velocity VX VY WZ --accel AX AY ALPHA [--dt S]",
     "  reserves: λ of the body twist VX VY WZ [m/s, m/s, rad/s]; σ_slip, σ_torque, σ_tip of the\n"
     "            requested twist rate AX AY ALPHA [m/s², m/s², rad/s²] at that twist; and one\n"
     "            limiter step of length dt (default 0.01 s) towards twist + rate·dt.\n"},
    {"report", "--config FILE [--v0 V] [--urdf FILE [--joint NAME=VALUE ...] [--sweep-joint NAME:FROM:TO:N]]",
     "  report:   Ψ of the velocity and slip spaces, extreme accelerations of the ξ = 0\n"
     "            section at rest, braking distance from V (default 1 m/s), climbing angle,\n"
     "            Thesis 1 marginal distance. With --urdf: the URDF's links give mass, CoG\n"
     "            and I_z (the YAML the rest), one object per joint configuration (--joint\n"
     "            values, other joints 0; --sweep-joint: N steps of one joint) with its mass,\n"
     "            cog, inertia_z and tip_over_braking_decel.\n"},
    {"plot", "--config FILE --out DIR [--script PY] [--python EXE]",
     "  plot:     PNGs of the ξ = 0 sections (slip, tip-over, torque, all), the polar velocity\n"
     "            limits at several ω, Ψ_f(h) for h = 0.1 r … 4.5 r, 3D views of the spaces\n"
     "            (geometry from this tool, drawn by scripts/kiwi_design_plot.py).\n"},
    {"mesh", "--config FILE --out DIR [--units normalised|si] [--format stl|ply|both]",
     "  mesh:     STL/PLY of the velocity space and the slip, tip-over, torque and combined\n"
     "            acceleration spaces at rest; JSON summary (volumes, files) on stdout.\n"},
    {"sweep", "--config FILE --param KEY --from A --to B --steps N [--v0 V]",
     "  sweep:    CSV of the report's values for KEY (mass, inertia_z, cog.x, cog.y, cog.z,\n"
     "            friction_coefficient, motor.voltage, …) from A to B in N steps; a progress\n"
     "            bar on stderr when stderr is a terminal.\n"},
};
const char* const kUsageEnd = "  JSON numbers are SI; null means unbounded. More in docs/design_tool.md.\n";

std::string usage() {
  std::string text = "usage: kiwi_design COMMAND OPTIONS   (kiwi_design COMMAND --help: one command)\n";
  for (const Command& c : kCommands) {
    const std::string name = c.name;
    text += "       kiwi_design " + name + std::string(9 - name.size(), ' ') + c.options + "\n";
  }
  for (const Command& c : kCommands) text += c.description;
  return text + kUsageEnd;
}

std::string usage(const Command& c) {
  return std::string("usage: kiwi_design ") + c.name + " " + c.options + "\n" + c.description + kUsageEnd;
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
  kc::ConstraintTag turning_binding;
  const double lambda_turn = kc::turningReserve(model, twist, model.params.usableFriction(), &turning_binding);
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
      .number("lambda_turn", lambda_turn)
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
      .object("turning_binding", bindingJson(turning_binding))
      .object("acceleration_binding",
              bindingJson(all.binding_row >= 0 ? accel.tag[all.binding_row] : kc::ConstraintTag{}))
      .number("dt", dt);
  std::cout << out.str() << "\n";
  return 0;
}

int runReport(Arguments& args) {
  if (args.has("--urdf") || args.has("--joint") || args.has("--sweep-joint")) {
    if (!args.has("--urdf")) throw UsageError{"--joint and --sweep-joint need --urdf"};
    return kc::cli::runReportUrdf(args);
  }
  args.rejectUnknown({"--config", "--v0"});
  const kc::RobotModel model = loadModel(args);
  const double v0 = args.has("--v0") ? args.numbers("--v0", 1)[0] : 1.0;
  if (v0 < 0.0) throw UsageError{"--v0: must be >= 0"};
  kc::JsonObject out;
  for (const auto& [key, value] : kc::reportValues(model, v0)) out.number(key, value);
  std::cout << out.str() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << usage();
    return kExitUsage;
  }
  // kiwi_design --help (argc 2: argv[1] alone is looked at) lists every command;
  // kiwi_design COMMAND … --help shows that command.
  if (kc::cli::printHelpIfAsked(2, argv, usage().c_str())) return 0;
  const std::string command = argv[1];
  for (const Command& c : kCommands)
    if (command == c.name && kc::cli::printHelpIfAsked(argc, argv, usage(c).c_str(), 2)) return 0;
  try {
    Arguments args(argc, argv, 2);
    if (command == "reserves") return runReserves(args);
    if (command == "report") return runReport(args);
    if (command == "plot") return kc::cli::runPlot(args);
    if (command == "mesh") return kc::cli::runMesh(args);
    if (command == "sweep") return kc::cli::runSweep(args);
    throw UsageError{"unknown command '" + command + "' (reserves, report, plot, mesh, sweep)"};
  } catch (const UsageError& e) {
    std::cerr << "kiwi_design: " << e.message << "\n";
    return kExitUsage;
  }
}

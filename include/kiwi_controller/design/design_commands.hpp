// The kiwi_design subcommands beyond `reserves` (thesis §5.2: the design application of
// Fig. 30, without MATLAB): the report's values, plots, meshes and parameter sweeps.
#pragma once

#include "kiwi_controller/core/halfspaces.hpp"
#include "kiwi_controller/core/mass_properties.hpp"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/common/cli_arguments.hpp"

#include <string>
#include <utility>
#include <vector>

namespace kiwi_controller {

/// The report of `kiwi_design report` as (key, value) pairs in output order; `sweep` prints
/// the same keys as CSV columns. SI units; the volumes and areas are in the Ψ-normalised
/// coordinates (angular axis × its scale, see velocityAngularScale).
std::vector<std::pair<std::string, double>> reportValues(const RobotModel& model, double initial_speed_mps);

/// The spaces the design tool draws and exports, at rest (twist 0).
enum class DesignSpace { kVelocity, kSlip, kTipOver, kTorque, kAllAcceleration };
const char* designSpaceName(DesignSpace space);  ///< file stem: velocity_space, accel_slip, …

/// The half-spaces of one space at rest, in SI coordinates (v_x, v_y, ω) or (v̇_x, v̇_y, ξ).
/// The tip-over space is a prism along ξ (Fig. 20); it is cut at the largest |ξ| of the
/// slip space so it can be drawn and measured.
HalfSpaceSet designSpaceSet(const RobotModel& model, DesignSpace space);

/// One configuration of a URDF's moving joints: the tree's position vector.
struct JointConfiguration {
  std::vector<double> q;
};
/// `joints` ("NAME=VALUE", the others 0) and, when `sweep` ("NAME:FROM:TO:STEPS") is given,
/// one configuration per step of that joint; bad input throws cli::UsageError (one line).
std::vector<JointConfiguration> jointConfigurations(const KinematicTree& tree, const std::vector<std::string>& joints,
                                                    const std::string& sweep);
/// The tip-over limit [m/s²] of braking from forward drive: the ray along −x of the tip-over
/// set at rest (the CoG decelerating while the robot moves along +x).
double tipOverBrakingDecel(const RobotModel& model);

namespace cli {
/// report --urdf FILE [--joint NAME=VALUE …] [--sweep-joint NAME:FROM:TO:STEPS].
int runReportUrdf(Arguments& args);
int runPlot(Arguments& args);
int runMesh(Arguments& args);
int runSweep(Arguments& args);
}  // namespace cli

}  // namespace kiwi_controller

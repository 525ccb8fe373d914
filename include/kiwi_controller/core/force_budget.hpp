// The friction budget of each wheel, for the amplifiers: the drive force the limiter's
// plan needs and the force interval the amplifier may use around it (docs/node.md
// "Force limits"). Beyond the thesis, which stops at the plan.
#pragma once

#include "kiwi_controller/core/robot_model.hpp"

namespace kiwi_controller {

/// Per wheel, rim forces [N] along the drive direction.
struct WheelForceBudget {
  WheelVector planned_force_N;  ///< F_drive of the planned twist rate (eq. 38 solved exactly)
  WheelVector planned_load_N;   ///< F_load at that plan
  /// The amplifier's clamp: min ≤ 0 ≤ max, and min ≤ planned ≤ max. Every combination of
  /// wheel forces inside these intervals keeps every wheel within clamp_friction · F_load
  /// (loads follow from the forces alone, so this holds whatever the wheels do).
  WheelVector min_force_N;
  WheelVector max_force_N;
  /// Headroom beyond [min(0, plan), max(0, plan)], as a fraction of clamp_friction · load.
  double headroom_fraction = 0.0;
  /// False when even the hull of 0 and the plan is not safe at clamp_friction for every
  /// combination (only for plans the limiter made outside the friction set: cornering
  /// faster than friction allows, motor limits relaxed). The interval is then that hull.
  bool guaranteed = true;
};

/// Budget for the twist rate `twist_rate` at the body twist `twist` (the limiter's
/// limited_accel at its measured twist). `clamp_friction` is the μ the clamp may reach
/// (a fraction of the configured μ, above the limiter's usable μ so the velocity loops
/// keep room to track). Requires model.has_dynamics; no allocation.
void wheelForceBudget(const RobotModel& model, const Twist& twist, const Twist& twist_rate,
                      double clamp_friction, WheelForceBudget& out);

}  // namespace kiwi_controller

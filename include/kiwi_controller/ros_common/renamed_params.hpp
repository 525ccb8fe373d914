// Parameters whose names changed (a unit suffix added): an old name a user still sets must
// stop the node with a line naming the new one, not be ignored while the default applies.
#pragma once

#include <ros/node_handle.h>

#include <string>
#include <utility>
#include <vector>

namespace kiwi_controller {

/// (old name, new name), both relative to the node handle, e.g. {"scan_rate", "scan_rate_hz"}.
using RenamedParams = std::vector<std::pair<std::string, std::string>>;

/// Empty when none of the old names is set; else one line naming every old name that is set
/// and its replacement, resolved in `nh`'s namespace:
/// "/kiwi_world_sim/scan_rate: renamed, set /kiwi_world_sim/scan_rate_hz instead".
std::string refuseRenamedParams(const ros::NodeHandle& nh, const RenamedParams& renamed);

}  // namespace kiwi_controller

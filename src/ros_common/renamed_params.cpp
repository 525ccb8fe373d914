#include "kiwi_controller/ros_common/renamed_params.hpp"

namespace kiwi_controller {

std::string refuseRenamedParams(const ros::NodeHandle& nh, const RenamedParams& renamed) {
  std::string line;
  for (const auto& names : renamed) {
    if (!nh.hasParam(names.first)) continue;
    if (!line.empty()) line += "; ";
    line += nh.resolveName(names.first) + ": renamed, set " + nh.resolveName(names.second) + " instead";
  }
  return line;
}

}  // namespace kiwi_controller

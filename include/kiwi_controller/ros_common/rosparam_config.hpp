// rosparam → FlatConfig, so ROS nodes accept and reject exactly what kiwi_design does.
#pragma once

#include "kiwi_controller/core/robot_config.hpp"

#include <ros/node_handle.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include <string>

namespace kiwi_controller {

/// Flattens an XmlRpc tree the way loadYamlFlatConfig flattens YAML (keys prefixed with
/// `prefix`, e.g. "robot"). Returns an error line, or empty.
std::string flattenXmlRpc(const XmlRpc::XmlRpcValue& value, const std::string& prefix, FlatConfig& out);

/// Reads the parameter `name` (e.g. "robot" under the node's private namespace) and parses
/// it as a robot description. The error names the parameter ("~robot/mass: must be > 0").
RobotConfigResult loadRobotConfigFromParam(const ros::NodeHandle& nh, const std::string& name = "robot");

}  // namespace kiwi_controller

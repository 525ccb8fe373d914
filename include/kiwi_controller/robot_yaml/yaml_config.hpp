// Robot YAML → FlatConfig (yaml-cpp). The node has its own rosparam → FlatConfig adapter.
#pragma once

#include "kiwi_controller/core/robot_config.hpp"

#include <string>

namespace kiwi_controller {

/// Reads `path` and flattens it. Returns an empty string on success, else one line
/// naming the problem ("config/x.yaml: no such file", "config/x.yaml:12: bad indentation").
std::string loadYamlFlatConfig(const std::string& path, FlatConfig& out);

/// Same, from text already in memory (for tests).
std::string parseYamlFlatConfig(const std::string& text, const std::string& source_name, FlatConfig& out);

}  // namespace kiwi_controller

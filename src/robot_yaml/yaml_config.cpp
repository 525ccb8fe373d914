#include "kiwi_controller/robot_yaml/yaml_config.hpp"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <sstream>

namespace kiwi_controller {

namespace {

std::string flatten(const YAML::Node& node, const std::string& key, FlatConfig& out) {
  switch (node.Type()) {
    case YAML::NodeType::Map:
      for (const auto& child : node) {
        const std::string name = child.first.as<std::string>();
        const std::string error = flatten(child.second, key.empty() ? name : key + "." + name, out);
        if (!error.empty()) return error;
      }
      return {};
    case YAML::NodeType::Sequence: {
      bool all_scalars = true;
      for (const auto& item : node) all_scalars &= item.IsScalar();
      if (all_scalars) {
        ConfigValue value;
        value.kind = ConfigValue::Kind::kList;
        for (const auto& item : node) value.items.push_back(item.as<std::string>());
        out[key] = value;
        return {};
      }
      for (std::size_t i = 0; i < node.size(); ++i) {
        const std::string error = flatten(node[i], key + "." + std::to_string(i), out);
        if (!error.empty()) return error;
      }
      return {};
    }
    case YAML::NodeType::Scalar: {
      ConfigValue value;
      value.text = node.as<std::string>();
      out[key] = value;
      return {};
    }
    case YAML::NodeType::Null:
      return key + ": has no value";
    default:
      return key + ": unsupported YAML node";
  }
}

}  // namespace

std::string parseYamlFlatConfig(const std::string& text, const std::string& source_name, FlatConfig& out) {
  out.clear();
  try {
    const YAML::Node root = YAML::Load(text);
    if (!root.IsMap()) return source_name + ": expected a YAML mapping with a 'robot:' section";
    return flatten(root, "", out);
  } catch (const YAML::Exception& e) {
    std::ostringstream message;
    message << source_name << ":" << (e.mark.line + 1) << ": " << e.msg;
    return message.str();
  }
}

std::string loadYamlFlatConfig(const std::string& path, FlatConfig& out) {
  std::ifstream file(path);
  if (!file) return path + ": cannot open (no such file or not readable)";
  std::stringstream buffer;
  buffer << file.rdbuf();
  return parseYamlFlatConfig(buffer.str(), path, out);
}

}  // namespace kiwi_controller

#include "kiwi_controller/ros_common/rosparam_config.hpp"

#include <cctype>
#include <sstream>

namespace kiwi_controller {

namespace {

std::string scalarText(const XmlRpc::XmlRpcValue& v) {
  std::ostringstream out;
  out.precision(17);
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeInt: out << static_cast<int>(v); break;
    case XmlRpc::XmlRpcValue::TypeDouble: out << static_cast<double>(v); break;
    case XmlRpc::XmlRpcValue::TypeBoolean: out << (static_cast<bool>(v) ? "true" : "false"); break;
    case XmlRpc::XmlRpcValue::TypeString: out << static_cast<std::string>(v); break;
    default: break;
  }
  return out.str();
}

bool isScalar(const XmlRpc::XmlRpcValue& v) {
  const auto t = v.getType();
  return t == XmlRpc::XmlRpcValue::TypeInt || t == XmlRpc::XmlRpcValue::TypeDouble ||
         t == XmlRpc::XmlRpcValue::TypeBoolean || t == XmlRpc::XmlRpcValue::TypeString;
}

}  // namespace

std::string flattenXmlRpc(const XmlRpc::XmlRpcValue& value, const std::string& key, FlatConfig& out) {
  XmlRpc::XmlRpcValue& v = const_cast<XmlRpc::XmlRpcValue&>(value);  // XmlRpc has no const accessors
  if (isScalar(v)) {
    ConfigValue c;
    c.text = scalarText(v);
    out[key] = c;
    return {};
  }
  if (v.getType() == XmlRpc::XmlRpcValue::TypeStruct) {
    for (auto it = v.begin(); it != v.end(); ++it) {
      const std::string error = flattenXmlRpc(it->second, key + "." + it->first, out);
      if (!error.empty()) return error;
    }
    return {};
  }
  if (v.getType() == XmlRpc::XmlRpcValue::TypeArray) {
    bool all_scalars = true;
    for (int i = 0; i < v.size(); ++i) all_scalars &= isScalar(v[i]);
    if (all_scalars) {
      ConfigValue c;
      c.kind = ConfigValue::Kind::kList;
      for (int i = 0; i < v.size(); ++i) c.items.push_back(scalarText(v[i]));
      out[key] = c;
      return {};
    }
    for (int i = 0; i < v.size(); ++i) {
      const std::string error = flattenXmlRpc(v[i], key + "." + std::to_string(i), out);
      if (!error.empty()) return error;
    }
    return {};
  }
  return key + ": unsupported parameter type";
}

RobotConfigResult loadRobotConfigFromParam(const ros::NodeHandle& nh, const std::string& name) {
  RobotConfigResult result;
  const std::string resolved = nh.resolveName(name);
  XmlRpc::XmlRpcValue tree;
  if (!nh.getParam(name, tree)) {
    result.error = resolved + ": missing (load a robot YAML, e.g. config/ethon.yaml, with rosparam)";
    return result;
  }
  FlatConfig flat;
  const std::string error = flattenXmlRpc(tree, "robot", flat);
  if (!error.empty()) {
    result.error = error;
    return result;
  }
  result = parseRobotConfig(flat);
  // Name the parameter as ROS users see it: "/node/robot/mass" rather than "robot.mass".
  auto rename = [&](std::string& text) {
    std::size_t at;
    while ((at = text.find("robot.")) != std::string::npos) {
      std::size_t end = at + 6;
      while (end < text.size() && (std::isalnum(static_cast<unsigned char>(text[end])) || text[end] == '_' ||
                                   text[end] == '.' || text[end] == '[' || text[end] == ']'))
        ++end;
      std::string path = text.substr(at + 6, end - at - 6);
      for (char& c : path)
        if (c == '.') c = '/';
      text.replace(at, end - at, resolved + "/" + path);
    }
  };
  rename(result.error);
  for (auto& note : result.notes) rename(note);
  return result;
}

}  // namespace kiwi_controller

// Command-line plumbing shared by the kiwi_design subcommands: "--name values…" options and
// the usage error that becomes exit code 2 with one line on stderr.
#pragma once

#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/core/robot_model.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace cli {

constexpr int kExitUsage = 2;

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
  /// Every value of `name` (a repeated option collects them all); at least one.
  std::vector<std::string> texts(const std::string& name) {
    auto it = options_.find(name);
    if (it == options_.end()) throw UsageError{"missing " + name};
    if (it->second.empty()) throw UsageError{name + ": expected a value"};
    return it->second;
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

/// The robot YAML at `path` as a flat config (for sweeps that edit keys).
inline FlatConfig loadFlatConfig(const std::string& path) {
  FlatConfig flat;
  const std::string error = loadYamlFlatConfig(path, flat);
  if (!error.empty()) throw UsageError{error};
  return flat;
}

/// A model with dynamics from a flat config; errors name `source` (the file).
inline RobotModel modelFromFlatConfig(const FlatConfig& flat, const std::string& source) {
  const RobotConfigResult config = parseRobotConfig(flat);
  if (!config.ok()) throw UsageError{source + ": " + config.error};
  RobotModelResult built = buildRobotModel(config.params);
  if (!built.ok()) throw UsageError{source + ": " + built.error};
  if (!built.model.has_dynamics)
    throw UsageError{source + ": acceleration limits need exactly three wheels (got " +
                     std::to_string(built.model.wheel_count) + ")"};
  return built.model;
}

/// The model of --config.
inline RobotModel loadModel(Arguments& args) {
  const std::string path = args.text("--config");
  return modelFromFlatConfig(loadFlatConfig(path), path);
}

}  // namespace cli
}  // namespace kiwi_controller

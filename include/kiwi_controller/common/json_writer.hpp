// A minimal JSON object writer for the command-line tools: numbers with 10 significant
// digits, non-finite numbers as null (JSON has no infinity; null = unbounded).
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace kiwi_controller {

class JsonObject {
 public:
  JsonObject& number(const std::string& key, double value) {
    return raw(key, formatNumber(value));
  }
  JsonObject& numbers(const std::string& key, const std::vector<double>& values) {
    std::string text = "[";
    for (std::size_t i = 0; i < values.size(); ++i) text += (i ? ", " : "") + formatNumber(values[i]);
    return raw(key, text + "]");
  }
  JsonObject& boolean(const std::string& key, bool value) { return raw(key, value ? "true" : "false"); }
  JsonObject& text(const std::string& key, const std::string& value) {
    std::string quoted = "\"";
    for (char c : value) {
      if (c == '"' || c == '\\') quoted += '\\';
      quoted += c;
    }
    return raw(key, quoted + "\"");
  }
  JsonObject& object(const std::string& key, const JsonObject& value) { return raw(key, value.str(1)); }
  /// A list of objects (one per line, for the plot data).
  JsonObject& objects(const std::string& key, const std::vector<JsonObject>& values) {
    std::string text = "[";
    for (std::size_t i = 0; i < values.size(); ++i) text += (i ? ",\n" : "\n") + values[i].str(1);
    return raw(key, text + "]");
  }
  JsonObject& integers(const std::string& key, const std::vector<int>& values) {
    std::string text = "[";
    for (std::size_t i = 0; i < values.size(); ++i) text += (i ? ", " : "") + std::to_string(values[i]);
    return raw(key, text + "]");
  }

  std::string str(int indent_level = 0) const {
    const std::string pad(2 * (indent_level + 1), ' '), close_pad(2 * indent_level, ' ');
    std::string out = "{\n";
    for (std::size_t i = 0; i < fields_.size(); ++i)
      out += pad + "\"" + fields_[i].first + "\": " + fields_[i].second + (i + 1 < fields_.size() ? ",\n" : "\n");
    return out + close_pad + "}";
  }

  /// The object on one line, `{"a": 1, "b": true}` (a tool's one JSON line).
  std::string line() const {
    std::string out = "{";
    for (std::size_t i = 0; i < fields_.size(); ++i)
      out += (i ? ", \"" : "\"") + fields_[i].first + "\": " + fields_[i].second;
    return out + "}";
  }

  static std::string formatNumber(double value) {
    if (!std::isfinite(value)) return "null";
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.10g", value);
    return buffer;
  }

 private:
  JsonObject& raw(const std::string& key, const std::string& value) {
    fields_.emplace_back(key, value);
    return *this;
  }
  std::vector<std::pair<std::string, std::string>> fields_;
};

}  // namespace kiwi_controller

// Parameter validation as a table: each field's rule, one message format. The first field
// that breaks its rule gives "<prefix><name>: must be <rule> (got <value>)".
#pragma once

#include <cmath>
#include <initializer_list>
#include <sstream>
#include <string>

namespace kiwi_controller {

struct FieldRule {
  enum class Kind { kPositive, kNonNegative, kRange };
  const char* name;
  double value;
  Kind kind;
  double low = 0.0, high = 0.0;  ///< kRange: [low, high]
  const char* note = "";         ///< appended to the rule, e.g. ", 0 = off"
};

inline FieldRule positive(const char* name, double value, const char* note = "") {
  return {name, value, FieldRule::Kind::kPositive, 0.0, 0.0, note};
}
inline FieldRule nonNegative(const char* name, double value, const char* note = "") {
  return {name, value, FieldRule::Kind::kNonNegative, 0.0, 0.0, note};
}
inline FieldRule inRange(const char* name, double value, double low, double high) {
  return {name, value, FieldRule::Kind::kRange, low, high};
}

/// Empty when every value is finite and keeps its rule, else the first one's line.
inline std::string checkFields(const std::string& prefix, std::initializer_list<FieldRule> rules) {
  for (const FieldRule& r : rules) {
    bool ok = std::isfinite(r.value);
    std::ostringstream rule;
    switch (r.kind) {
      case FieldRule::Kind::kPositive: ok = ok && r.value > 0.0; rule << "> 0"; break;
      case FieldRule::Kind::kNonNegative: ok = ok && r.value >= 0.0; rule << ">= 0"; break;
      case FieldRule::Kind::kRange:
        ok = ok && r.value >= r.low && r.value <= r.high;
        rule << "in [" << r.low << ", " << r.high << "]";
        break;
    }
    if (ok) continue;
    std::ostringstream out;
    out << prefix << r.name << ": must be " << rule.str() << r.note << " (got " << r.value << ")";
    return out.str();
  }
  return {};
}

}  // namespace kiwi_controller

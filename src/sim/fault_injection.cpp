#include "kiwi_controller/sim/fault_injection.hpp"

#include "kiwi_controller/sim/plant.hpp"

#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>

namespace kiwi_controller {
namespace sim {

namespace {

using Kind = FaultCommand::Kind;

const std::map<std::string, Kind>& kinds() {
  static const std::map<std::string, Kind> k = {
      {"silence", Kind::kSilence}, {"encoder", Kind::kEncoder}, {"overcurrent", Kind::kOvercurrent},
      {"restart", Kind::kRestart}, {"drop", Kind::kDrop},       {"duplicate", Kind::kDuplicate},
      {"garbage", Kind::kGarbage}, {"clear", Kind::kClear},         {"imu_nan", Kind::kImuNan},
      {"imu_freeze", Kind::kImuFreeze}, {"imu_silence", Kind::kImuSilence}, {"imu_saturate", Kind::kImuSaturate}};
  return k;
}

const char* name(Kind kind) {
  for (const auto& kv : kinds())
    if (kv.second == kind) return kv.first.c_str();
  return "?";
}

bool parseNumber(const std::string& text, double& out) {
  if (text.empty()) return false;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && std::isfinite(out);
}

}  // namespace

std::string parseFaultCommand(const std::string& text, FaultCommand& out) {
  std::istringstream in(text);
  std::string word;
  if (!(in >> word)) return "empty fault command";
  const auto kind = kinds().find(word);
  if (kind == kinds().end())
    return "unknown fault '" + word + "' (silence, encoder, overcurrent, restart, drop, duplicate, garbage, imu_nan, imu_freeze, imu_silence, imu_saturate, clear)";
  FaultCommand c;
  c.kind = kind->second;
  std::map<std::string, double> args;
  while (in >> word) {
    const std::size_t eq = word.find('=');
    if (eq == std::string::npos || eq == 0) return "'" + word + "': expected key=value";
    const std::string key = word.substr(0, eq);
    double value = 0.0;
    if (!parseNumber(word.substr(eq + 1), value)) return key + "=" + word.substr(eq + 1) + ": not a finite number";
    if (args.count(key)) return key + ": given twice";
    args[key] = value;
  }
  // Which keys each kind takes, which of them are required.
  std::map<std::string, bool> allowed;  // key → required
  switch (c.kind) {
    case Kind::kSilence:
    case Kind::kEncoder:
    case Kind::kOvercurrent: allowed = {{"wheel", true}, {"duration", true}}; break;
    case Kind::kRestart: allowed = {{"wheel", true}, {"off", false}}; break;
    case Kind::kDrop:
    case Kind::kDuplicate: allowed = {{"probability", true}, {"duration", true}}; break;
    case Kind::kGarbage: allowed = {{"rate", true}, {"duration", true}}; break;
    case Kind::kImuNan:
    case Kind::kImuFreeze:
    case Kind::kImuSilence:
    case Kind::kImuSaturate: allowed = {{"duration", true}}; break;
    case Kind::kClear: break;
  }
  for (const auto& kv : args)
    if (!allowed.count(kv.first)) return std::string(name(c.kind)) + ": unknown key '" + kv.first + "'";
  for (const auto& kv : allowed)
    if (kv.second && !args.count(kv.first)) return std::string(name(c.kind)) + ": missing " + kv.first + "=";
  if (args.count("wheel")) {
    const double w = args["wheel"];
    if (w != std::floor(w) || w < 1 || w > kSimWheels) return "wheel=" + std::to_string(w) + ": must be 1..3";
    c.wheel = static_cast<int>(w) - 1;
  }
  auto duration = [](double d, const char* key, double& out_s) -> std::string {
    if (!(d > 0.0 && d <= 3600.0)) return std::string(key) + "=" + std::to_string(d) + ": must be in (0, 3600] s";
    out_s = d;
    return {};
  };
  std::string e;
  if (args.count("duration") && !(e = duration(args["duration"], "duration", c.duration_s)).empty()) return e;
  if (c.kind == Kind::kRestart) {
    c.duration_s = 0.2;  // a quick power glitch: shorter than the master's heartbeat timeout
    if (args.count("off") && !(e = duration(args["off"], "off", c.duration_s)).empty()) return e;
  }
  if (args.count("probability")) {
    c.probability = args["probability"];
    if (!(c.probability >= 0.0 && c.probability <= 1.0))
      return "probability=" + std::to_string(c.probability) + ": must be in [0, 1]";
  }
  if (args.count("rate")) {
    c.rate_hz = args["rate"];
    if (!(c.rate_hz > 0.0 && c.rate_hz <= 100000.0)) return "rate=" + std::to_string(c.rate_hz) + ": must be in (0, 1e5] Hz";
  }
  out = c;
  return {};
}

std::string formatFaultCommand(const FaultCommand& c) {
  std::ostringstream s;
  s << name(c.kind);
  switch (c.kind) {
    case Kind::kSilence:
    case Kind::kEncoder:
    case Kind::kOvercurrent: s << " wheel=" << c.wheel + 1 << " duration=" << c.duration_s; break;
    case Kind::kRestart: s << " wheel=" << c.wheel + 1 << " off=" << c.duration_s; break;
    case Kind::kDrop:
    case Kind::kDuplicate: s << " probability=" << c.probability << " duration=" << c.duration_s; break;
    case Kind::kGarbage: s << " rate=" << c.rate_hz << " duration=" << c.duration_s; break;
    case Kind::kImuNan:
    case Kind::kImuFreeze:
    case Kind::kImuSilence:
    case Kind::kImuSaturate: s << " duration=" << c.duration_s; break;
    case Kind::kClear: break;
  }
  return s.str();
}

}  // namespace sim
}  // namespace kiwi_controller

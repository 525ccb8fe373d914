#include "kiwi_controller/master/bus_load.hpp"
#include "kiwi_controller/can/wire_model.h"
#include "kiwi_controller/common/format_number.hpp"
#include "kiwi_protocol/kiwi_canopen.h"

#include <cmath>
#include <cstdio>

namespace kiwi_controller {
namespace master {

int classicFrameBits(int data_bytes, bool worst_case_stuffing) {
  return can::classicFrameBits(data_bytes, false, worst_case_stuffing);
}

double fdFrameBits(int data_bytes, double data_ratio, bool worst_case_stuffing) {
  const int n = data_bytes < 0 ? 0 : data_bytes > 16 ? 16 : data_bytes;
  const int dynamic_stuffing = (4 + 8 * n) / 4;  // ESI, DLC and data: ⌊(5 + 8n − 1)/4⌋
  const double nominal = 29 + (worst_case_stuffing ? 4 : 0);  // 17 arbitration/control + 12 ACK..IFS
  const double data = 33 + 8 * n + (worst_case_stuffing ? dynamic_stuffing : 0);
  return nominal + data / data_ratio;
}

namespace {

double frameBits(const BusTrafficConfig& c, int data_bytes, bool worst_case_stuffing) {
  return c.fd_data_ratio > 0 ? fdFrameBits(data_bytes, c.fd_data_ratio, worst_case_stuffing)
                             : classicFrameBits(data_bytes, worst_case_stuffing);
}

}  // namespace

const char* toString(DriveProfile profile) {
  switch (profile) {
    case DriveProfile::kKiwi: return "kiwi";
    case DriveProfile::kCia402: return "cia402";
  }
  return "?";
}

bool parseDriveProfile(const std::string& text, DriveProfile& out) {
  if (text == "kiwi") out = DriveProfile::kKiwi;
  else if (text == "cia402") out = DriveProfile::kCia402;
  else return false;
  return true;
}

namespace {

// The cyclic frames of one control cycle, per drive unless named "SYNC".
std::vector<FrameKind> cyclicFrames(const BusTrafficConfig& c) {
  const double rate = c.control_rate_hz, drives = c.drives;
  const double status_rate = rate / (c.status_pdo_sync_divider < 1 ? 1 : c.status_pdo_sync_divider);
  std::vector<FrameKind> frames;
  if (c.profile == DriveProfile::kKiwi) {
    frames.push_back({"RPDO1 controlword, target velocity, mode", KIWI_CO_RPDO1_DLC, rate * drives});
    if (c.force_budget) frames.push_back({"RPDO3 torque offset, limits", KIWI_CO_RPDO3_DLC, rate * drives});
    frames.push_back({"SYNC", c.sync_counter ? 1 : 0, rate});
    frames.push_back({"TPDO1 position, velocity, statusword", KIWI_CO_TPDO1_DLC, rate * drives});
    frames.push_back({"TPDO2 currents, bus voltage, fault bits", KIWI_CO_TPDO2_DLC, status_rate * drives});
  } else {
    frames.push_back({"RPDO1 0x6040 controlword, 0x60FF target velocity", 6, rate * drives});
    if (c.force_budget) frames.push_back({"RPDO2 0x60B2 torque offset, 0x60E0/0x60E1 limits", 6, rate * drives});
    frames.push_back({"SYNC", c.sync_counter ? 1 : 0, rate});
    frames.push_back({"TPDO1 0x6041 statusword, 0x606C velocity actual", 6, rate * drives});
    frames.push_back({"TPDO2 0x6064 position actual", 4, status_rate * drives});
  }
  return frames;
}

std::string percent(double fraction) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f %%", fraction * 100.0);
  return text;
}

std::string kbits(double bitrate_bps) { return formatNumber(bitrate_bps / 1000.0) + " kbit/s"; }

// "1000 kbit/s", or with FD frames "1000 kbit/s CAN FD (data phase 4000 kbit/s)".
std::string busRate(const BusTrafficConfig& c, double bitrate_bps) {
  if (!(c.fd_data_ratio > 0)) return kbits(bitrate_bps);
  return kbits(bitrate_bps) + " CAN FD (data phase " + kbits(bitrate_bps * c.fd_data_ratio) + ")";
}

}  // namespace

BusLoad computeBusLoad(const BusTrafficConfig& c, double bitrate_bps, double load_limit) {
  BusLoad load;
  load.frames = cyclicFrames(c);
  const double rate = c.control_rate_hz > 0 ? c.control_rate_hz : 1.0;
  for (const FrameKind& f : load.frames) {
    load.bits_per_cycle_nominal += f.per_second / rate * frameBits(c, f.data_bytes, false);
    load.bits_per_cycle_worst += f.per_second / rate * frameBits(c, f.data_bytes, true);
    load.frames_per_s += f.per_second;
  }
  // Traffic that does not scale with the control rate.
  double other_bits_per_s = 0.0, other_bits_per_s_nominal = 0.0;
  if (c.heartbeat_period_s > 0) {
    const FrameKind heartbeat{"heartbeat", KIWI_CO_HEARTBEAT_DLC, c.drives / c.heartbeat_period_s};
    other_bits_per_s = heartbeat.per_second * frameBits(c, heartbeat.data_bytes, true);
    other_bits_per_s_nominal = heartbeat.per_second * frameBits(c, heartbeat.data_bytes, false);
    load.frames_per_s += heartbeat.per_second;
    load.frames.push_back(heartbeat);
  }
  load.bits_per_s_worst = load.bits_per_cycle_worst * c.control_rate_hz + other_bits_per_s;
  if (bitrate_bps > 0) {
    load.load_worst = load.bits_per_s_worst / bitrate_bps;
    load.load_nominal =
        (load.bits_per_cycle_nominal * c.control_rate_hz + other_bits_per_s_nominal) / bitrate_bps;
    const double budget = load_limit * bitrate_bps - other_bits_per_s;
    load.max_control_rate_hz = budget > 0 ? std::floor(budget / load.bits_per_cycle_worst) : 0.0;
  }
  return load;
}

std::string checkBusLoad(const BusTrafficConfig& c, double bitrate_bps, double load_limit) {
  if (!(bitrate_bps > 0)) return {};
  const BusLoad load = computeBusLoad(c, bitrate_bps, load_limit);
  if (load.load_worst <= load_limit) return {};
  return "control_rate_hz " + formatNumber(c.control_rate_hz) + " Hz on a " + busRate(c, bitrate_bps) +
         " bus: worst-case load " + percent(load.load_worst) + " exceeds can_bus_load_limit " +
         percent(load_limit) + " (at most " + formatNumber(load.max_control_rate_hz) + " Hz fit, " +
         toString(c.profile) + " profile)";
}

std::string describeBusLoad(const BusTrafficConfig& c, double bitrate_bps, double load_limit) {
  const BusLoad load = computeBusLoad(c, bitrate_bps, load_limit);
  std::string text = "CAN bus load (" + std::string(toString(c.profile)) + " profile): " +
                     formatNumber(load.bits_per_cycle_worst) + " bits per cycle worst case (" +
                     formatNumber(load.bits_per_cycle_nominal) + " without stuff bits)";
  if (!(bitrate_bps > 0)) return text + "; no bitrate (can_bitrate_bps 0): not checked";
  return text + " at " + formatNumber(c.control_rate_hz) + " Hz on " + busRate(c, bitrate_bps) + ": " +
         percent(load.load_worst) + " worst case, " + percent(load.load_nominal) + " nominal; at most " +
         formatNumber(load.max_control_rate_hz) + " Hz within " + percent(load_limit);
}

std::string busLoadTableMarkdown(double load_limit) {
  struct Column {
    const char* title;
    DriveProfile profile;
    bool force_budget;
    int status_divider;
    double fd_data_ratio;
  };
  const Column columns[] = {
      {"kiwi, force budget", DriveProfile::kKiwi, true, 1, 0.0},
      {"kiwi", DriveProfile::kKiwi, false, 1, 0.0},
      {"kiwi, force budget, TPDO2 every 10th SYNC (default)", DriveProfile::kKiwi, true, 10, 0.0},
      {"cia402, force budget", DriveProfile::kCia402, true, 1, 0.0},
      {"cia402", DriveProfile::kCia402, false, 1, 0.0},
      {"cia402, force budget, TPDO2 every 10th SYNC (default)", DriveProfile::kCia402, true, 10, 0.0},
      {"kiwi, default, CAN FD (data phase at 4 × the bitrate)", DriveProfile::kKiwi, true, 10, 4.0},
      {"cia402, default, CAN FD (data phase at 4 × the bitrate)", DriveProfile::kCia402, true, 10, 4.0},
  };
  std::string text = "| bitrate |";
  for (const Column& c : columns) text += std::string(" ") + c.title + " |";
  text += "\n|---|";
  for (std::size_t i = 0; i < sizeof columns / sizeof columns[0]; ++i) text += "---|";
  text += "\n";
  for (double bitrate : {125e3, 250e3, 500e3, 1e6}) {
    text += "| " + kbits(bitrate) + " |";
    for (const Column& c : columns) {
      BusTrafficConfig config;
      config.profile = c.profile;
      config.force_budget = c.force_budget;
      config.status_pdo_sync_divider = c.status_divider;
      config.fd_data_ratio = c.fd_data_ratio;
      const BusLoad load = computeBusLoad(config, bitrate, load_limit);
      text += " " + formatNumber(load.max_control_rate_hz) + " Hz (" + formatNumber(load.bits_per_cycle_worst) + " bits) |";
    }
    text += "\n";
  }
  // README's headline row (scripts/update_readme_figures.sh): the default mapping's highest
  // rate at 500 kbit/s and 1 Mbit/s, classical and FD, both profiles.
  auto rate = [&](DriveProfile profile, double bitrate, double fd_data_ratio) {
    BusTrafficConfig config;
    config.profile = profile;
    config.status_pdo_sync_divider = 10;
    config.fd_data_ratio = fd_data_ratio;
    return formatNumber(computeBusLoad(config, bitrate, load_limit).max_control_rate_hz);
  };
  text += "\n<!-- figure: Highest control rate within " + formatNumber(100.0 * load_limit) +
          " % of the bus at 500 kbit/s / 1 Mbit/s, default mapping and force budget: kiwi / cia402 profile, classical CAN; CAN FD (4 x data phase) | " +
          rate(DriveProfile::kKiwi, 500e3, 0.0) + " / " + rate(DriveProfile::kKiwi, 1e6, 0.0) + " Hz, " +
          rate(DriveProfile::kCia402, 500e3, 0.0) + " / " + rate(DriveProfile::kCia402, 1e6, 0.0) + " Hz; FD " +
          rate(DriveProfile::kKiwi, 500e3, 4.0) + " / " + rate(DriveProfile::kKiwi, 1e6, 4.0) + " Hz, " +
          rate(DriveProfile::kCia402, 500e3, 4.0) + " / " + rate(DriveProfile::kCia402, 1e6, 4.0) + " Hz -->\n";
  return text;
}

}  // namespace master
}  // namespace kiwi_controller

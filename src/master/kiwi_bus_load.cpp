// kiwi_bus_load: the CAN bus load of a master configuration, or the table of the highest
// control rate per bitrate (docs/can_protocol.md, "Bus load"). ROS-free.
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/master/bus_load.hpp"
#include "kiwi_controller/master/can_master.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

const char kUsage[] = R"(usage: kiwi_bus_load [--rate HZ] [--bitrate BPS] [--profile kiwi|cia402] [--no-force-budget]
                     [--status-divider N] [--fd-data-ratio R] [--limit FRACTION] | --table
  The worst-case CAN 2.0A load of the node's cyclic frames (RPDOs, SYNC, TPDOs, heartbeats),
  as the node computes it at start-up. Defaults: 100 Hz, 1000000 bit/s, kiwi, force budget on,
  TPDO2 on every 10th SYNC (the node's feedback_tpdo2_divider), limit 0.8.
  --fd-data-ratio R  every frame CAN FD with bit-rate switch, the data phase at R (1..16) times
           the bitrate (the node with can_fd: FdFramingTransport)
  --table  the highest control rate within the limit for 125k..1M bit/s and both drive
           profiles, as a markdown table (docs/can_protocol.md)
  Exit code 0, or 1 when the load exceeds the limit; 2 for a bad argument.
)";

int usageError(const std::string& line) {
  std::fprintf(stderr, "kiwi_bus_load: %s\n", line.c_str());
  return 2;
}

bool number(const char* text, double& out) {
  errno = 0;
  char* end = nullptr;
  out = std::strtod(text, &end);
  return end != text && *end == '\0' && errno != ERANGE && std::isfinite(out);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace kiwi_controller::master;
  if (kiwi_controller::cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  BusTrafficConfig config;
  config.status_pdo_sync_divider = MasterConfig().tpdo2_sync_divider;  // the node's default
  double bitrate_bps = 1e6, limit = 0.8;
  for (int i = 1; i < argc; ++i) {
    const std::string option = argv[i];
    if (option == "--table") {
      std::fputs(busLoadTableMarkdown(limit).c_str(), stdout);
      return 0;
    }
    if (option == "--no-force-budget") {
      config.force_budget = false;
      continue;
    }
    if (i + 1 >= argc) return usageError(option + ": needs a value (see --help)");
    const std::string value = argv[++i];
    double x = 0.0;
    if (option == "--profile") {
      if (!parseDriveProfile(value, config.profile)) return usageError("--profile: '" + value + "' is not kiwi or cia402");
      continue;
    }
    if (!number(value.c_str(), x)) return usageError(option + ": '" + value + "' is not a number");
    if (option == "--rate" && x > 0) config.control_rate_hz = x;
    else if (option == "--bitrate" && x > 0) bitrate_bps = x;
    else if (option == "--limit" && x > 0 && x <= 1) limit = x;
    else if (option == "--status-divider" && x >= 1 && x <= 240 && x == std::floor(x)) config.status_pdo_sync_divider = int(x);
    else if (option == "--fd-data-ratio" && x >= 1 && x <= 16) config.fd_data_ratio = x;
    else if (option == "--rate" || option == "--bitrate" || option == "--limit" || option == "--status-divider" ||
             option == "--fd-data-ratio")
      return usageError(option + ": " + value + " is out of range (see --help)");
    else return usageError("unknown option " + option);
  }
  std::printf("%s\n", describeBusLoad(config, bitrate_bps, limit).c_str());
  const std::string error = checkBusLoad(config, bitrate_bps, limit);
  if (!error.empty()) std::printf("%s\n", error.c_str());
  return error.empty() ? 0 : 1;
}

// kiwi_amplifier_stack CAN_INTERFACE [SECONDS]: three firmware amplifiers (nodes 1-3) with
// the firmware's reference DC motors on CAN_INTERFACE ("udp://239.255.0.1:30000", "vcan0"),
// in real time (sim::RealtimeAmplifierBank), for SECONDS (default: until SIGINT/SIGTERM).
// The node's bus peer for the latency benchmark (test/node/benchmark.sh) when the
// simulator is not wanted.
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/loop/loop_timing.hpp"
#include "kiwi_controller/sim/amplifier_bank.hpp"

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>

namespace {
const char* const kUsage =
    "usage: kiwi_amplifier_stack CAN_INTERFACE [SECONDS]\n"
    "  Three firmware amplifiers (CANopen nodes 1-3) with DC motor models on CAN_INTERFACE\n"
    "  (\"udp://239.255.0.1:30000\", \"vcan0\"), in real time, for SECONDS (default: until\n"
    "  SIGINT/SIGTERM): the node's bus peer for test/node/benchmark.sh. More in docs/node.md.\n";
volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  using namespace kiwi_controller;
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  if (argc < 2 || argc > 3) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  double seconds = -1.0;
  if (argc > 2) {
    char* end = nullptr;
    seconds = std::strtod(argv[2], &end);
    if (end == argv[2] || *end != '\0' || !(seconds > 0.0)) {
      std::fprintf(stderr, "kiwi_amplifier_stack: SECONDS '%s': must be a number > 0\n", argv[2]);
      return 2;
    }
  }
  std::string error;
  auto transport = can::openTransport(argv[1], &error);
  if (!transport) {
    std::fprintf(stderr, "kiwi_amplifier_stack: %s: %s\n", argv[1], error.c_str());
    return 1;
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  const std::string described = transport->describe();
  auto amplifiers = sim::RealtimeAmplifierBank::start(sim::firmwareReferenceBank(3), std::move(transport), &error);
  if (!amplifiers) {
    std::fprintf(stderr, "kiwi_amplifier_stack: %s\n", error.c_str());
    return 1;
  }
  std::fprintf(stderr, "kiwi_amplifier_stack: 3 amplifiers on %s\n", described.c_str());
  const double end = master::monotonicNow_s() + seconds;
  while (!g_stop && (seconds < 0 || master::monotonicNow_s() < end)) {
    timespec t{0, 20 * 1000 * 1000};
    nanosleep(&t, nullptr);
  }
  return 0;
}

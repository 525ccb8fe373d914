// kiwi_amplifier_stack CAN_INTERFACE [SECONDS]: three firmware amplifiers (nodes 1-3) with
// DC motor models on CAN_INTERFACE ("udp://239.255.0.1:30000", "vcan0"), in real time,
// for SECONDS (default: until SIGINT/SIGTERM). The node's bus peer for the latency
// benchmark (test/node/benchmark.sh) when the simulator is not wanted.
#include "support/realtime_amplifiers.hpp"

#include "kiwi_controller/common/cli_help.hpp"

#include <csignal>
#include <cstdio>
#include <cstdlib>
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
  if (kiwi_controller::cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  std::string error;
  auto transport = kiwi_controller::can::openTransport(argv[1], &error);
  if (!transport) {
    std::fprintf(stderr, "kiwi_amplifier_stack: %s: %s\n", argv[1], error.c_str());
    return 1;
  }
  const double seconds = argc > 2 ? std::atof(argv[2]) : -1.0;
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::fprintf(stderr, "kiwi_amplifier_stack: 3 amplifiers on %s\n", transport->describe().c_str());
  kiwi_test::RealtimeAmplifiers amps(std::move(transport));
  const double end = kiwi_controller::master::monotonicNow_s() + seconds;
  while (!g_stop && (seconds < 0 || kiwi_controller::master::monotonicNow_s() < end)) {
    timespec t{0, 20 * 1000 * 1000};
    nanosleep(&t, nullptr);
  }
  return 0;
}

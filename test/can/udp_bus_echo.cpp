// Test peer for the python-can interface (test/can/kiwi_udp_bus_test.py): a C++
// UdpBusTransport endpoint on the bus URL given as argv[1] (roslaunch's __name:=/__log:=
// arguments are ignored) that
//   - sends a beacon, 0x7E5 with dlc 0, every 50 ms until it has received a frame,
//   - answers a standard 0x7E4 (dlc 0) with 0x7E6: its counters, dlc 8, little-endian
//     u16 malformed_dropped, u16 sequence_gaps, u32 frames_received,
//   - sends every other frame, classical or CAN FD, back unchanged (id, flags, length, data).
// It runs until it is killed.
#include "kiwi_controller/can/udp_bus_transport.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

using namespace kiwi_controller::can;

int main(int argc, char** argv) {
  std::string url;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "__", 2) != 0) url = argv[i];
  }
  if (url.empty()) {
    std::fprintf(stderr, "usage: kiwi_test_udp_bus_echo udp://239.X.Y.Z:PORT\n");
    return 2;
  }
  std::string error;
  auto bus = UdpBusTransport::open(url, &error);
  if (!bus) {
    std::fprintf(stderr, "kiwi_test_udp_bus_echo: %s\n", error.c_str());
    return 1;
  }
  constexpr uint32_t kStatsRequest = 0x7E4, kBeacon = 0x7E5, kStatsReply = 0x7E6;
  bool heard = false;
  for (;;) {
    CanFdFrame frame;
    const Status status = bus->receiveFd(frame, std::chrono::milliseconds(50));
    if (status == Status::kTimeout || status == Status::kWouldBlock) {
      if (!heard) bus->send(makeFrame(kBeacon, 0, 0));
      continue;
    }
    if (status != Status::kOk) {
      std::fprintf(stderr, "kiwi_test_udp_bus_echo: receive: %s\n", toString(status));
      return 1;
    }
    heard = true;
    if (frame.id == kStatsRequest && frame.flags == 0 && frame.length == 0) {
      const TransportStats stats = bus->stats();
      const UdpBusStats udp = bus->udpStats();
      const uint16_t malformed = static_cast<uint16_t>(stats.malformed_dropped);
      const uint16_t gaps = static_cast<uint16_t>(udp.sequence_gaps);
      const uint32_t received = static_cast<uint32_t>(stats.frames_received);
      const uint8_t data[8] = {uint8_t(malformed), uint8_t(malformed >> 8), uint8_t(gaps), uint8_t(gaps >> 8),
                               uint8_t(received), uint8_t(received >> 8), uint8_t(received >> 16),
                               uint8_t(received >> 24)};
      bus->send(makeFrame(kStatsReply, 0, 8, data));
      continue;
    }
    const Status sent = bus->sendFd(frame);
    if (sent != Status::kOk) {
      std::fprintf(stderr, "kiwi_test_udp_bus_echo: echo of %s: %s\n", formatFdFrame(frame).c_str(), toString(sent));
    }
  }
}

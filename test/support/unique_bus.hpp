// A userspace-bus URL of its own for each test (test/can): a random multicast group and port,
// so parallel test runs (and other buses on this host) never see each other's frames.
#pragma once

#include <sys/random.h>
#include <unistd.h>

#include <cstdint>
#include <string>

namespace kiwi_test {

/// "udp://239.A.B.C:PORT" + `option` (e.g. "?bitrate=125000").
inline std::string uniqueBusUrl(const std::string& option = "") {
  uint32_t random_bits = 0;
  if (::getrandom(&random_bits, sizeof(random_bits), 0) != sizeof(random_bits)) random_bits = ::getpid();
  const unsigned second_octet = 200 + (random_bits & 0x1F);
  const unsigned third_octet = (random_bits >> 5) & 0xFF;
  const unsigned fourth_octet = 1 + ((random_bits >> 13) % 254);
  const unsigned port = 40000 + ((random_bits >> 21) % 20000);
  return "udp://239." + std::to_string(second_octet) + "." + std::to_string(third_octet) + "." +
         std::to_string(fourth_octet) + ":" + std::to_string(port) + option;
}

}  // namespace kiwi_test

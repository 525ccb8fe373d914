// A userspace-bus URL of its own for each test (test/can): a random multicast group and port,
// so parallel test runs (and other buses on this host) never see each other's frames; and
// the helpers the bus tests share.
#pragma once

#include <sys/random.h>
#include <time.h>
#include <unistd.h>

#include <cstdint>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "kiwi_controller/can/udp_bus_transport.h"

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

/// The monotonic clock [ns], as the userspace bus's wire model times frames.
inline int64_t monotonicNs() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
}

/// The bus at `url`; a test failure naming the open error when it cannot be opened.
inline std::unique_ptr<kiwi_controller::can::UdpBusTransport> openUdpBusOrFail(const std::string& url) {
  std::string error;
  auto transport = kiwi_controller::can::UdpBusTransport::open(url, &error);
  EXPECT_NE(transport, nullptr) << error;
  return transport;
}

}  // namespace kiwi_test

// openTransport(): selection by the can_interface string and its error messages.
#include <gtest/gtest.h>

#include <string>

#include "kiwi_controller/can/socketcan_transport.h"
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"

namespace kc = kiwi_controller::can;

namespace {
std::string openError(const std::string& can_interface) {
  std::string error;
  auto transport = kc::openTransport(can_interface, &error);
  EXPECT_EQ(transport, nullptr) << can_interface;
  return error;
}
}  // namespace

TEST(OpenTransport, UdpUrlOpensTheUdpBus) {
  std::string error;
  auto transport = kc::openTransport("udp://239.255.77.1:30999", &error);
  ASSERT_NE(transport, nullptr) << error;
  EXPECT_EQ(transport->describe().rfind("udp://239.255.77.1:30999 (udp multicast bus on lo, sender ", 0), 0u)
      << transport->describe();
  EXPECT_NE(dynamic_cast<kc::UdpBusTransport*>(transport.get()), nullptr);
  EXPECT_GE(transport->pollFd(), 0);
}

TEST(OpenTransport, BadUdpUrlsAreRejectedWithTheReason) {
  EXPECT_EQ(openError("udp://1.2.3.4:5"), "can_interface 'udp://1.2.3.4:5': not a multicast group in 239.0.0.0/8");
  EXPECT_EQ(openError("udp://224.0.0.251:5353"),
            "can_interface 'udp://224.0.0.251:5353': not a multicast group in 239.0.0.0/8");
  EXPECT_EQ(openError("udp://239.1.2.3"), "can_interface 'udp://239.1.2.3': missing :PORT (expected udp://239.X.Y.Z:PORT)");
  EXPECT_EQ(openError("udp://239.1.2.3:0"), "can_interface 'udp://239.1.2.3:0': port '0' is not a number in 1..65535");
  EXPECT_EQ(openError("udp://239.1.2.3:65536"),
            "can_interface 'udp://239.1.2.3:65536': port '65536' is not a number in 1..65535");
  EXPECT_EQ(openError("udp://239.1.2.3:30x"), "can_interface 'udp://239.1.2.3:30x': port '30x' is not a number in 1..65535");
  EXPECT_EQ(openError("udp://canbus:30000"), "can_interface 'udp://canbus:30000': 'canbus' is not a dotted IPv4 address");
  EXPECT_EQ(openError("udp://239.1.2:30000"), "can_interface 'udp://239.1.2:30000': '239.1.2' is not a dotted IPv4 address");
}

TEST(OpenTransport, BitrateOptionIsParsedStrictly) {
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=abc"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=abc': bitrate 'abc' is not a whole number of bit/s in "
            "10000..1000000");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate="),
            "can_interface 'udp://239.1.2.3:30000?bitrate=': bitrate '' is not a whole number of bit/s in 10000..1000000");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=125000.5"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=125000.5': bitrate '125000.5' is not a whole number of bit/s "
            "in 10000..1000000");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=9999"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=9999': bitrate '9999' is not a whole number of bit/s in "
            "10000..1000000");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=1000001"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=1000001': bitrate '1000001' is not a whole number of bit/s "
            "in 10000..1000000");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?rate=125000"),
            "can_interface 'udp://239.1.2.3:30000?rate=125000': unknown option 'rate=125000' (expected ?bitrate=N "
            "with N in 10000..1000000 bit/s)");
  EXPECT_EQ(openError("udp://239.1.2.3:30000?bitrate=125000&bitrate=250000"),
            "can_interface 'udp://239.1.2.3:30000?bitrate=125000&bitrate=250000': bitrate given twice");
  EXPECT_EQ(openError("udp://239.1.2.3:30x?bitrate=125000"),
            "can_interface 'udp://239.1.2.3:30x?bitrate=125000': port '30x' is not a number in 1..65535");

  kc::UdpBusAddress address;
  std::string error;
  ASSERT_TRUE(kc::parseUdpBusUrl("udp://239.1.2.3:30000?bitrate=125000", &address, &error)) << error;
  EXPECT_EQ(address.port, 30000);
  EXPECT_EQ(address.bitrate_bps, 125000u);
  ASSERT_TRUE(kc::parseUdpBusUrl("udp://239.1.2.3:30000", &address, &error)) << error;
  EXPECT_EQ(address.bitrate_bps, 0u);

  auto transport = kc::openTransport("udp://239.255.77.1:30999?bitrate=1000000", &error);
  ASSERT_NE(transport, nullptr) << error;
  auto* udp = dynamic_cast<kc::UdpBusTransport*>(transport.get());
  ASSERT_NE(udp, nullptr);
  EXPECT_EQ(udp->udpStats().bitrate_bps, 1000000u);
  EXPECT_FALSE(udp->ownFramesFilteredInKernel()) << "own frames take part in arbitration";
  EXPECT_EQ(transport->describe().rfind("udp://239.255.77.1:30999?bitrate=1000000 (udp multicast bus on lo, sender ", 0), 0u)
      << transport->describe();
}

TEST(OpenTransport, UnknownSchemeAndBadNamesAreRejected) {
  EXPECT_EQ(openError("tcp://239.1.2.3:4"),
            "can_interface 'tcp://239.1.2.3:4': unknown scheme (expected udp://239.X.Y.Z:PORT or a CAN interface name)");
  EXPECT_EQ(openError(""),
            "can_interface '': not a valid interface name (expected e.g. can0, vcan0, or udp://239.X.Y.Z:PORT)");
  EXPECT_EQ(openError("averyveryverylongname0"),
            "can_interface 'averyveryverylongname0': not a valid interface name (expected e.g. can0, vcan0, or "
            "udp://239.X.Y.Z:PORT)");
}

TEST(OpenTransport, MissingCanInterfaceNamesTheProblem) {
  std::string reason;
  const std::string error = openError("can7");
  if (!kc::socketCanAvailable(&reason)) {
    // This machine's kernel has no CAN (errno 97): say so and point at the alternatives.
    EXPECT_EQ(error, "SocketCAN not available in this kernel (AF_CAN: " + reason +
                         "); use a udp:// bus URL or run in a VM with vcan");
  } else {
    EXPECT_EQ(error, "can_interface 'can7': no such CAN interface (No such device)");
  }
}

TEST(OpenTransport, NullErrorPointerIsAllowed) {
  EXPECT_EQ(kc::openTransport("udp://1.2.3.4:5", nullptr), nullptr);
}

TEST(Frames, ValidationLimits) {
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x7FF, 0, 8)), kc::Status::kOk);
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x800, 0, 0)), kc::Status::kInvalidFrame);
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x1FFFFFFF, KIWI_CAN_FLAG_EXTENDED, 0)), kc::Status::kOk);
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x20000000, KIWI_CAN_FLAG_EXTENDED, 0)), kc::Status::kInvalidFrame);
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x1, 0, 9)), kc::Status::kInvalidFrame);
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x1, KIWI_CAN_FLAG_RTR, 8)), kc::Status::kOk);
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x1FFFFFFF, KIWI_CAN_FLAG_ERROR, 8)), kc::Status::kOk);
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x40, KIWI_CAN_FLAG_ERROR | KIWI_CAN_FLAG_RTR, 8)), kc::Status::kInvalidFrame);
  EXPECT_EQ(kc::validateFrame(kc::makeFrame(0x1, 0x08, 0)), kc::Status::kInvalidFrame);
  EXPECT_STREQ(kc::toString(kc::Status::kNoBufferSpace), "no buffer space");
  EXPECT_EQ(kc::formatFrame(kc::makeFrame(0x18DAF110, KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR, 0)),
            "0x18DAF110 EXT RTR [0]");
  const uint8_t bytes[3] = {1, 0xAB, 0xFF};
  EXPECT_EQ(kc::formatFrame(kc::makeFrame(0x123, 0, 3, bytes)), "0x123 [3] 01 AB FF");
}

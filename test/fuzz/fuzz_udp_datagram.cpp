// libFuzzer target: the userspace CAN bus's datagram decoder on arbitrary bytes. Whatever it
// accepts is a valid CAN frame, and its re-encoding decodes to the same datagram (padding
// past the DLC is ignored on receipt and written as zeros).
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"

#include <cstddef>
#include <cstdint>
#include <cstring>

using namespace kiwi_controller::can;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  udp_wire::Datagram datagram;
  if (udp_wire::decode(data, size, &datagram) != udp_wire::DecodeResult::kOk) return 0;
  if (size != udp_wire::kDatagramSize) __builtin_trap();
  if (validateFrame(datagram.frame) != Status::kOk) __builtin_trap();
  uint8_t again[udp_wire::kDatagramSize];
  udp_wire::encode(datagram, again);
  udp_wire::Datagram round_trip;
  if (udp_wire::decode(again, sizeof again, &round_trip) != udp_wire::DecodeResult::kOk) __builtin_trap();
  if (!framesEqual(round_trip.frame, datagram.frame) || round_trip.sender_id != datagram.sender_id ||
      round_trip.sequence != datagram.sequence)
    __builtin_trap();
  // Bytes the sender may set: everything but the padding.
  if (std::memcmp(again, data, 24 + (datagram.frame.flags & KIWI_CAN_FLAG_RTR ? 0 : datagram.frame.dlc)) != 0)
    __builtin_trap();
  return 0;
}

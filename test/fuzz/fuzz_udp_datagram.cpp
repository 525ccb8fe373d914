// libFuzzer target: the userspace CAN bus's datagram decoders on arbitrary bytes, the classical
// 32-byte datagram and the 88-byte CAN FD one. Whatever they accept is a valid frame, and its
// re-encoding decodes to the same datagram (padding past the length is ignored on receipt and
// written as zeros). The FD decoder agrees with the classical one on 32-byte datagrams, and
// the wire model's frame bits of what it accepts are within a CAN FD frame's bounds.
#include "kiwi_controller/can/transport.h"
#include "kiwi_controller/can/udp_bus_transport.h"
#include "kiwi_controller/can/wire_model.h"

#include <cstddef>
#include <cstdint>
#include <cstring>

using namespace kiwi_controller::can;

namespace {

void checkClassic(const uint8_t* data, std::size_t size) {
  udp_wire::Datagram datagram;
  if (udp_wire::decode(data, size, &datagram) != udp_wire::DecodeResult::kOk) return;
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
}

void checkFd(const uint8_t* data, std::size_t size) {
  udp_wire::FdDatagram datagram;
  const udp_wire::DecodeResult result = udp_wire::decodeFd(data, size, &datagram);
  if (size == udp_wire::kDatagramSize) {
    udp_wire::Datagram classic;
    if (udp_wire::decode(data, size, &classic) != result) __builtin_trap();
  }
  if (result != udp_wire::DecodeResult::kOk) return;
  if (size != udp_wire::kDatagramSize && size != udp_wire::kFdDatagramSize) __builtin_trap();
  if (!isValidFdFrame(datagram.frame)) __builtin_trap();
  const bool fd = (datagram.frame.flags & kFdFlagFd) != 0;
  if (fd != (size == udp_wire::kFdDatagramSize)) __builtin_trap();
  uint8_t again[udp_wire::kFdDatagramSize];
  if (udp_wire::encodeFd(datagram, again) != size) __builtin_trap();
  udp_wire::FdDatagram round_trip;
  if (udp_wire::decodeFd(again, size, &round_trip) != udp_wire::DecodeResult::kOk) __builtin_trap();
  if (!fdFramesEqual(round_trip.frame, datagram.frame) || round_trip.sender_id != datagram.sender_id ||
      round_trip.sequence != datagram.sequence)
    __builtin_trap();
  const std::size_t payload = (datagram.frame.flags & KIWI_CAN_FLAG_RTR) ? 0 : datagram.frame.length;
  if (std::memcmp(again, data, 24 + payload) != 0) __builtin_trap();
  // 0..64 bytes: at most 36 + 13 + 8 nominal and 37 + 512 + 130 data bits, at least 47 in all.
  const FrameBits bits = frameBits(datagram.frame, true);
  if (bits.nominal < 30 || bits.nominal > 57 + 549 + 138 || bits.data < 0 || bits.data > 679 || bits.total() < 47)
    __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  checkClassic(data, size);
  checkFd(data, size);
  return 0;
}

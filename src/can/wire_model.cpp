#include "kiwi_controller/can/wire_model.h"

#include <algorithm>
#include <cmath>

namespace kiwi_controller {
namespace can {

int classicFrameBits(int data_bytes, bool extended, bool worst_case_stuffing) {
  const int n = data_bytes < 0 ? 0 : (data_bytes > 8 ? 8 : data_bytes);
  const int bits = (extended ? 67 : 47) + 8 * n;
  const int stuffed = (extended ? 54 : 34) + 8 * n;
  return worst_case_stuffing ? bits + (stuffed - 1) / 4 : bits;
}

int frameWireBits(const kiwi_can_frame_t& frame, bool worst_case_stuffing) {
  const bool error = (frame.flags & KIWI_CAN_FLAG_ERROR) != 0;
  const bool extended = !error && (frame.flags & KIWI_CAN_FLAG_EXTENDED) != 0;
  const int data_bytes = (frame.flags & KIWI_CAN_FLAG_RTR) ? 0 : frame.dlc;
  return classicFrameBits(data_bytes, extended, worst_case_stuffing);
}

FrameBits fdFrameBits(int data_bytes, bool extended, bool brs, bool worst_case_stuffing) {
  int n = data_bytes < 0 ? 0 : (data_bytes > kCanFdMaxLength ? kCanFdMaxLength : data_bytes);
  while (!isValidFdLength(n)) ++n;
  const int arbitration = extended ? 36 : 17;  // SOF .. BRS
  constexpr int kTail = 13;                     // CRC delimiter, ACK, ACK delimiter, EOF, IFS
  const int data = n <= 16 ? 32 + 8 * n : 37 + 8 * n;  // ESI .. CRC with its fixed stuff bits
  int nominal_stuff = 0, data_stuff = 0;
  if (worst_case_stuffing) {
    const int stuffed = arbitration + 5 + 8 * n;  // SOF .. end of data
    const int all = (stuffed - 1) / 4;
    nominal_stuff = brs ? (arbitration - 2) / 4 : all;
    data_stuff = all - nominal_stuff;
  }
  FrameBits bits;
  if (brs) {
    bits.nominal = arbitration + kTail + nominal_stuff;
    bits.data = data + data_stuff;
  } else {
    bits.nominal = arbitration + kTail + data + nominal_stuff + data_stuff;
  }
  return bits;
}

FrameBits frameBits(const CanFdFrame& frame, bool worst_case_stuffing) {
  if (frame.flags & kFdFlagFd) {
    return fdFrameBits(frame.length, (frame.flags & KIWI_CAN_FLAG_EXTENDED) != 0, (frame.flags & kFdFlagBrs) != 0,
                       worst_case_stuffing);
  }
  kiwi_can_frame_t classic{};
  classic.id = frame.id;
  classic.flags = frame.flags;
  classic.dlc = frame.length;
  FrameBits bits;
  bits.nominal = frameWireBits(classic, worst_case_stuffing);
  return bits;
}

int64_t frameTimeNs(const FrameBits& bits, double bitrate_bps, double data_bitrate_bps) {
  const double data_rate = data_bitrate_bps > 0.0 ? data_bitrate_bps : bitrate_bps;
  return static_cast<int64_t>(std::llround(static_cast<double>(bits.nominal) * 1e9 / bitrate_bps +
                                           static_cast<double>(bits.data) * 1e9 / data_rate));
}

uint32_t arbitrationKey(const kiwi_can_frame_t& frame) {
  const uint32_t rtr = (frame.flags & KIWI_CAN_FLAG_RTR) ? 1u : 0u;
  if ((frame.flags & KIWI_CAN_FLAG_EXTENDED) && !(frame.flags & KIWI_CAN_FLAG_ERROR)) {
    const uint32_t id = frame.id & 0x1FFFFFFFu;
    const uint32_t base = id >> 18, extension = id & 0x3FFFFu;
    return (base << 21) | (1u << 20) /* SRR */ | (1u << 19) /* IDE */ | (extension << 1) | rtr;
  }
  return ((frame.id & 0x7FFu) << 21) | (rtr << 20);
}

int64_t wireTimeNs(int bits, double bitrate_bps) {
  return static_cast<int64_t>(std::llround(static_cast<double>(bits) * 1e9 / bitrate_bps));
}

WireBus makeWireBus(double bitrate_bps, bool worst_case_stuffing, double data_bitrate_bps) {
  WireBus bus;
  bus.bitrate_bps = bitrate_bps;
  bus.data_bitrate_bps = data_bitrate_bps;
  bus.worst_case_stuffing = worst_case_stuffing;
  return bus;
}

bool wireOffer(WireBus& bus, const kiwi_can_frame_t& frame, int64_t offered_ns, uint64_t sender, bool own) {
  return wireOffer(bus, toFdFrame(frame), offered_ns, sender, own);
}

bool wireOffer(WireBus& bus, const CanFdFrame& frame, int64_t offered_ns, uint64_t sender, bool own) {
  ++bus.frames_offered;
  if (wireQueued(bus) >= WireBus::kCapacity) {
    ++bus.overflow_dropped;
    return false;
  }
  WireEntry& entry = bus.waiting[bus.waiting_count++];
  entry = WireEntry{};
  entry.frame = frame;
  entry.offered_ns = offered_ns;
  entry.sequence = bus.next_sequence++;
  entry.sender = sender;
  // FD frames arbitrate like classical data frames: RRS (dominant) sits where RTR does,
  // FDF comes after the arbitration field.
  kiwi_can_frame_t head{};
  head.id = frame.id;
  head.flags = frame.flags & (KIWI_CAN_FLAG_EXTENDED | KIWI_CAN_FLAG_RTR | KIWI_CAN_FLAG_ERROR);
  entry.key = arbitrationKey(head);
  const FrameBits bits = frameBits(frame, bus.worst_case_stuffing);
  entry.bits = bits.total();
  entry.data_bits = bits.data;
  entry.own = own;
  return true;
}

void wireAdvance(WireBus& bus, int64_t now_ns) {
  while (bus.waiting_count > 0) {
    int64_t earliest = INT64_MAX;
    for (std::size_t i = 0; i < bus.waiting_count; ++i) earliest = std::min(earliest, bus.waiting[i].offered_ns);
    const int64_t arbitration_ns = std::max(bus.idle_at_ns, earliest);
    if (arbitration_ns > now_ns) return;
    // Each sender's oldest waiting frame (its transmit queue's head); a sender's later
    // frames are offered later, so its head is offered by the arbitration if any is.
    std::array<std::size_t, WireBus::kCapacity> heads;
    std::size_t head_count = 0;
    for (std::size_t i = 0; i < bus.waiting_count; ++i) {
      const WireEntry& e = bus.waiting[i];
      std::size_t h = 0;
      while (h < head_count && bus.waiting[heads[h]].sender != e.sender) ++h;
      if (h == head_count) heads[head_count++] = i;
      else if (e.sequence < bus.waiting[heads[h]].sequence) heads[h] = i;
    }
    std::size_t winner = bus.waiting_count;
    for (std::size_t h = 0; h < head_count; ++h) {
      const std::size_t i = heads[h];
      const WireEntry& e = bus.waiting[i];
      if (e.offered_ns > arbitration_ns) continue;
      if (winner == bus.waiting_count) {
        winner = i;
        continue;
      }
      const WireEntry& w = bus.waiting[winner];
      if (e.key < w.key || (e.key == w.key && (e.offered_ns < w.offered_ns ||
                                                (e.offered_ns == w.offered_ns && e.sequence < w.sequence))))
        winner = i;
    }
    WireEntry entry = bus.waiting[winner];
    bus.waiting[winner] = bus.waiting[--bus.waiting_count];
    entry.start_ns = arbitration_ns;
    entry.end_ns = arbitration_ns + frameTimeNs(FrameBits{entry.bits - entry.data_bits, entry.data_bits},
                                                bus.bitrate_bps, bus.data_bitrate_bps);
    bus.idle_at_ns = entry.end_ns;
    bus.scheduled[(bus.scheduled_head + bus.scheduled_count) % WireBus::kCapacity] = entry;
    ++bus.scheduled_count;
  }
}

bool wirePopDue(WireBus& bus, int64_t now_ns, WireEntry* out) {
  if (bus.scheduled_count == 0) return false;
  const WireEntry& head = bus.scheduled[bus.scheduled_head];
  if (head.end_ns > now_ns) return false;
  *out = head;
  bus.scheduled_head = (bus.scheduled_head + 1) % WireBus::kCapacity;
  --bus.scheduled_count;
  return true;
}

int64_t wireNextEventNs(const WireBus& bus) {
  if (bus.scheduled_count > 0) return bus.scheduled[bus.scheduled_head].end_ns;
  if (bus.waiting_count == 0) return INT64_MAX;
  int64_t earliest = INT64_MAX;
  for (std::size_t i = 0; i < bus.waiting_count; ++i) earliest = std::min(earliest, bus.waiting[i].offered_ns);
  return std::max(bus.idle_at_ns, earliest);
}

}  // namespace can
}  // namespace kiwi_controller

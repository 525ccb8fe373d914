// The bus's own physics, ROS-free: how long a classical or CAN FD frame occupies the wire, and
// when each of a set of offered frames finishes on a bus of a given bitrate (one frame on
// the wire at a time; when the bus becomes idle, the lowest arbitration field among the
// senders' next frames wins; each sender transmits its own frames in the order offered, as
// a SocketCAN interface's FIFO transmit queue does). Plain data and pure functions over a fixed-capacity queue: no
// allocation after construction, an offer beyond the capacity is counted and dropped.
// Used by the userspace bus's `?bitrate=` option (docs/can_transport.md, "Bitrate").
#ifndef KIWI_CONTROLLER_CAN_WIRE_MODEL_H
#define KIWI_CONTROLLER_CAN_WIRE_MODEL_H

#include <array>
#include <cstddef>
#include <cstdint>

#include "kiwi_controller/can/can_fd_frame.h"
#include "kiwi_protocol/can_frame.h"

namespace kiwi_controller {
namespace can {

/// Bits one classical CAN data frame occupies on the wire, the 3-bit interframe space
/// included. CAN 2.0A (11-bit id): 47 + 8n; CAN 2.0B (29-bit id): 67 + 8n. With the worst
/// case of bit stuffing, one stuff bit per 4 bits of the g + 8n stuffed bits (g = 34 base,
/// 54 extended; Davis et al., "Controller Area Network (CAN) schedulability analysis",
/// Real-Time Systems 35, 2007, eq. 1): + ⌊(g − 1 + 8n) / 4⌋. n = 0..8 data bytes (clamped).
int classicFrameBits(int data_bytes, bool extended, bool worst_case_stuffing);

/// The frame's bits on the wire: a remote request carries no data bytes whatever its dlc.
/// An error frame (KIWI_CAN_FLAG_ERROR, a controller's report) is counted like a standard
/// data frame of its dlc: the model does not know error signalling.
int frameWireBits(const kiwi_can_frame_t& frame, bool worst_case_stuffing);

/// The arbitration field as the bus compares it, bit by bit, lowest wins: 11-bit base id,
/// RTR (standard) or SRR (extended, recessive), IDE, the 18 extension bits, RTR (extended).
/// So a standard frame beats an extended one with the same base id, and a data frame beats
/// a remote request with the same id.
uint32_t arbitrationKey(const kiwi_can_frame_t& frame);

/// Wire time in ns at `bitrate_bps`, rounded to the nearest ns.
int64_t wireTimeNs(int bits, double bitrate_bps);

/// A frame's bits in its two phases: `nominal` at the (arbitration) bitrate, `data` at the
/// CAN FD data bitrate. Classical frames and FD frames without BRS have data = 0.
struct FrameBits {
  int nominal = 0;
  int data = 0;
  int total() const { return nominal + data; }
};

/// A CAN FD data frame (ISO 11898-1:2015), n data bytes (a valid FD length; others are
/// rounded up to the next one, above 64 clamped), 3-bit interframe space included.
///   Arbitration phase: SOF, 11-bit id, RRS, IDE, FDF, res, BRS = 17 bits (extended: SOF,
///     11 bits, SRR, IDE, 18 bits, RRS, FDF, res, BRS = 36); after the data phase CRC
///     delimiter, ACK slot, ACK delimiter, 7 EOF, 3 IFS = 13 bits. The rate switches at the
///     sample points of BRS and of the CRC delimiter; both bits are counted whole here, at
///     the nominal rate (an upper bound of under one data bit each way).
///   Data phase: ESI, 4 DLC, 8n data, 4-bit stuff count (3 bits Gray-coded + parity), the
///     CRC: 17 bits for n <= 16, 21 above, with the fixed stuff bits of the CRC field (one
///     before the stuff count and one after every 4 bits: 6 for CRC-17, 7 for CRC-21):
///     5 + 8n + 4 + 17 + 6 = 32 + 8n (n <= 16), 37 + 8n (n > 16).
///   Dynamic stuffing covers SOF to the end of the data field, g = 22 + 8n bits (41 + 8n
///     extended); at worst one stuff bit after the 5th bit and every 4 bits thereafter:
///     ⌊(g − 1) / 4⌋ in all, of which those after bits 5, 9, … before the last arbitration
///     bit (⌊(a − 2) / 4⌋, a = 17 or 36) are at the nominal rate, the rest at the data rate.
/// Without BRS (or brs = false) everything is nominal.
FrameBits fdFrameBits(int data_bytes, bool extended, bool brs, bool worst_case_stuffing);

/// The frame's bits: an FD frame (kFdFlagFd) as fdFrameBits, with its BRS; any other as
/// frameWireBits, all nominal.
FrameBits frameBits(const CanFdFrame& frame, bool worst_case_stuffing);

/// Wire time in ns of `bits`: nominal bits at `bitrate_bps`, data bits at
/// `data_bitrate_bps` (0: the nominal rate), rounded to the nearest ns.
int64_t frameTimeNs(const FrameBits& bits, double bitrate_bps, double data_bitrate_bps);

struct WireEntry {
  CanFdFrame frame{};  ///< classical or FD
  int64_t offered_ns = 0;  ///< when the frame was offered to the bus
  int64_t start_ns = 0;    ///< when it won arbitration (valid once scheduled)
  int64_t end_ns = 0;      ///< when its last bit (interframe space included) left the wire
  uint64_t sequence = 0;   ///< order of offer: a sender's frames go in it; breaks ties
  uint64_t sender = 0;     ///< who offered it (the UDP bus: the datagram's sender id)
  uint32_t key = 0;        ///< arbitrationKey(frame)
  int bits = 0;            ///< frameBits(frame).total()
  int data_bits = 0;       ///< frameBits(frame).data: the FD data phase's share of bits
  bool own = false;        ///< caller's tag (the UDP bus: our own looped-back frame)
};

/// One bus as one receiver sees it. Frames are offered (wireOffer) at their times, the
/// schedule is committed up to a time (wireAdvance) and finished frames are taken in
/// wire order (wirePopDue).
struct WireBus {
  static constexpr std::size_t kCapacity = 256;  ///< frames waiting + scheduled, together

  double bitrate_bps = 0.0;
  double data_bitrate_bps = 0.0;  ///< CAN FD data phase (BRS frames); 0: bitrate_bps
  bool worst_case_stuffing = true;
  int64_t idle_at_ns = INT64_MIN;  ///< end of the last scheduled frame
  uint64_t next_sequence = 0;
  std::array<WireEntry, kCapacity> waiting{};  ///< offered, not yet won arbitration; unordered
  std::size_t waiting_count = 0;
  std::array<WireEntry, kCapacity> scheduled{};  ///< ring in end-time order
  std::size_t scheduled_head = 0, scheduled_count = 0;
  uint64_t frames_offered = 0;
  uint64_t overflow_dropped = 0;  ///< offers refused because kCapacity frames were queued
};

WireBus makeWireBus(double bitrate_bps, bool worst_case_stuffing = true, double data_bitrate_bps = 0.0);

/// Offers `sender`'s frame at `offered_ns` (a sender's offers in time order). False (and overflow_dropped + 1) when the queue is full.
/// Offers need not come in time order, but an offer older than an arbitration already
/// committed by wireAdvance only takes part in the following ones.
bool wireOffer(WireBus& bus, const kiwi_can_frame_t& frame, int64_t offered_ns, uint64_t sender, bool own = false);
/// The same for a classical or FD frame.
bool wireOffer(WireBus& bus, const CanFdFrame& frame, int64_t offered_ns, uint64_t sender, bool own = false);

/// Commits every arbitration that happens at or before `now_ns`: while frames wait, the
/// bus's next arbitration is at max(idle_at, earliest offer); each sender's oldest frame
/// offered by then contends, the lowest arbitrationKey wins (equal keys, two senders with
/// the same id: the earlier offer), starts then and ends after its wire time.
void wireAdvance(WireBus& bus, int64_t now_ns);

/// The next scheduled frame whose end_ns <= now_ns, removed into *out; false if none.
bool wirePopDue(WireBus& bus, int64_t now_ns, WireEntry* out);

/// When something next becomes due: the first scheduled frame's end, else the next
/// arbitration time; INT64_MAX when the bus is empty.
int64_t wireNextEventNs(const WireBus& bus);

inline std::size_t wireQueued(const WireBus& bus) { return bus.waiting_count + bus.scheduled_count; }

}  // namespace can
}  // namespace kiwi_controller

#endif  // KIWI_CONTROLLER_CAN_WIRE_MODEL_H

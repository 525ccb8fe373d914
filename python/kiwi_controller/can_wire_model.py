"""The userspace bus's wire model for python-can endpoints (docs/can_transport.md, "Bitrate").

The same model as the C++ endpoint's (include/kiwi_controller/can/wire_model.h), so a python
tool on ``udp://…?bitrate=N`` sees frames when a CAN wire of that bitrate would deliver them:
one frame on the wire at a time; when the bus becomes idle each sender's oldest waiting frame
contends and the lowest arbitration field wins; frame lengths with worst-case bit stuffing and
the 3-bit interframe space. Times are integer nanoseconds on one monotonic clock.
"""

from dataclasses import dataclass
from typing import List, Optional, Tuple

FLAG_EXTENDED = 0x01
FLAG_RTR = 0x02
FLAG_ERROR = 0x04
FLAG_FD = 0x08
FLAG_BRS = 0x10
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
CAPACITY = 256  # frames waiting + scheduled, as WireBus::kCapacity
INT64_MAX = (1 << 63) - 1


def classic_frame_bits(data_bytes: int, extended: bool, worst_case_stuffing: bool = True) -> int:
    """Bits of a classical data frame, interframe space included: 47 + 8n (2.0A), 67 + 8n
    (2.0B), + floor((g - 1 + 8n) / 4) stuff bits at worst (g = 34 base, 54 extended)."""
    n = min(max(data_bytes, 0), 8)
    bits = (67 if extended else 47) + 8 * n
    stuffed = (54 if extended else 34) + 8 * n
    return bits + (stuffed - 1) // 4 if worst_case_stuffing else bits


def frame_wire_bits(flags: int, dlc: int, worst_case_stuffing: bool = True) -> int:
    """A remote request carries no data; an error frame counts as a standard one of its dlc."""
    error = bool(flags & FLAG_ERROR)
    extended = not error and bool(flags & FLAG_EXTENDED)
    return classic_frame_bits(0 if flags & FLAG_RTR else dlc, extended, worst_case_stuffing)


def fd_frame_bits(data_bytes: int, extended: bool, brs: bool, worst_case_stuffing: bool = True) -> Tuple[int, int]:
    """(nominal, data) bits of a CAN FD frame, as the C++ fdFrameBits (wire_model.h): 17 (36
    extended) arbitration bits + 13 after the CRC at the nominal rate; 32 + 8n (n <= 16) or
    37 + 8n data-phase bits (ESI, DLC, data, stuff count, CRC-17/21 with fixed stuff bits);
    floor((g - 1) / 4) dynamic stuff bits at worst over g = 22 + 8n (41 + 8n), of which
    floor((a - 2) / 4) in the arbitration phase. Without BRS all bits are nominal."""
    n = min(max(data_bytes, 0), 64)
    n = next(length for length in FD_LENGTHS if length >= n)
    arbitration = 36 if extended else 17
    data = 32 + 8 * n if n <= 16 else 37 + 8 * n
    nominal_stuff = data_stuff = 0
    if worst_case_stuffing:
        every = (arbitration + 5 + 8 * n - 1) // 4
        nominal_stuff = (arbitration - 2) // 4 if brs else every
        data_stuff = every - nominal_stuff
    if brs:
        return arbitration + 13 + nominal_stuff, data + data_stuff
    return arbitration + 13 + data + nominal_stuff + data_stuff, 0


def frame_bits(flags: int, dlc: int, worst_case_stuffing: bool = True) -> Tuple[int, int]:
    """(nominal, data) bits: an FD frame (flags & FLAG_FD) as fd_frame_bits, else all nominal."""
    if flags & FLAG_FD:
        return fd_frame_bits(dlc, bool(flags & FLAG_EXTENDED), bool(flags & FLAG_BRS), worst_case_stuffing)
    return frame_wire_bits(flags, dlc, worst_case_stuffing), 0


def frame_time_ns(bits: Tuple[int, int], bitrate_bps: float, data_bitrate_bps: float = 0.0) -> int:
    data_rate = data_bitrate_bps if data_bitrate_bps > 0 else bitrate_bps
    return int(round(bits[0] * 1e9 / bitrate_bps + bits[1] * 1e9 / data_rate))


def arbitration_key(can_id: int, flags: int) -> int:
    """The arbitration field compared bit by bit, lowest wins: base id, RTR/SRR, IDE,
    the 18 extension bits, RTR."""
    rtr = 1 if flags & FLAG_RTR else 0
    if flags & FLAG_EXTENDED and not flags & FLAG_ERROR:
        can_id &= 0x1FFFFFFF
        base, extension = can_id >> 18, can_id & 0x3FFFF
        return (base << 21) | (1 << 20) | (1 << 19) | (extension << 1) | rtr
    return ((can_id & 0x7FF) << 21) | (rtr << 20)


def wire_time_ns(bits: int, bitrate_bps: float) -> int:
    return int(round(bits * 1e9 / bitrate_bps))


@dataclass
class WireEntry:
    frame: object       # the caller's frame (kiwi_udp: (can_id, flags, dlc, data))
    offered_ns: int
    sequence: int
    sender: int
    key: int
    bits: Tuple[int, int]  # (nominal, data)
    own: bool = False
    start_ns: int = 0
    end_ns: int = 0


class WireBus:
    """One bus as one receiver sees it: offer() frames at their times, advance() commits the
    arbitrations up to now, pop_due() takes finished frames in wire order."""

    def __init__(self, bitrate_bps: float, worst_case_stuffing: bool = True, data_bitrate_bps: float = 0.0):
        self.bitrate_bps = float(bitrate_bps)
        self.data_bitrate_bps = float(data_bitrate_bps)
        self.worst_case_stuffing = worst_case_stuffing
        self.idle_at_ns = -(1 << 63)
        self.next_sequence = 0
        self.waiting: List[WireEntry] = []
        self.scheduled: List[WireEntry] = []  # end-time order
        self.frames_offered = 0
        self.overflow_dropped = 0

    def queued(self) -> int:
        return len(self.waiting) + len(self.scheduled)

    def offer(self, frame, can_id: int, flags: int, dlc: int, offered_ns: int, sender: int, own: bool = False) -> bool:
        self.frames_offered += 1
        if self.queued() >= CAPACITY:
            self.overflow_dropped += 1
            return False
        # An FD frame arbitrates like a classical data frame (RRS where RTR is).
        key = arbitration_key(can_id, flags & (FLAG_EXTENDED | FLAG_RTR | FLAG_ERROR))
        self.waiting.append(WireEntry(frame, offered_ns, self.next_sequence, sender, key,
                                      frame_bits(flags, dlc, self.worst_case_stuffing), own))
        self.next_sequence += 1
        return True

    def advance(self, now_ns: int) -> None:
        while self.waiting:
            arbitration_ns = max(self.idle_at_ns, min(e.offered_ns for e in self.waiting))
            if arbitration_ns > now_ns:
                return
            heads = {}
            for e in self.waiting:  # each sender's oldest waiting frame: its transmit queue's head
                head = heads.get(e.sender)
                if head is None or e.sequence < head.sequence:
                    heads[e.sender] = e
            contenders = [e for e in heads.values() if e.offered_ns <= arbitration_ns]
            winner = min(contenders, key=lambda e: (e.key, e.offered_ns, e.sequence))
            self.waiting.remove(winner)
            winner.start_ns = arbitration_ns
            winner.end_ns = arbitration_ns + frame_time_ns(winner.bits, self.bitrate_bps, self.data_bitrate_bps)
            self.idle_at_ns = winner.end_ns
            self.scheduled.append(winner)

    def pop_due(self, now_ns: int) -> Optional[WireEntry]:
        if self.scheduled and self.scheduled[0].end_ns <= now_ns:
            return self.scheduled.pop(0)
        return None

    def next_event_ns(self) -> int:
        """The first scheduled frame's end, else the next arbitration; INT64_MAX when empty."""
        if self.scheduled:
            return self.scheduled[0].end_ns
        if not self.waiting:
            return INT64_MAX
        return max(self.idle_at_ns, min(e.offered_ns for e in self.waiting))

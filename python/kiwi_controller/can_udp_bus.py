"""python-can interface for kiwi_controller's userspace CAN bus (docs/can_transport.md).

The bus is UDP multicast on the loopback interface, one 32-byte datagram per frame, exactly
as the C++ `UdpBusTransport` (src/can/udp_bus_transport.cpp) sends and reads it:

    off size field
      0   4  magic "KCAN"
      4   1  version, 1
      5   1  flags: bit 0 extended id, bit 1 RTR, bit 2 error frame
      6   1  dlc 0..8
      7   1  reserved, 0
      8   8  sender id (random per endpoint, little-endian)
     16   4  sequence number (per sender, +1 per datagram, wraps)
     20   4  CAN id, without flag bits
     24   8  data; bytes past dlc (all of them for RTR) are 0

A CAN FD frame (python-can's ``Message.is_fd``) travels in the 88-byte FD datagram: the same
header with version 2, flags with bit 3 FD (bit 4 BRS = ``bitrate_switch``, bit 5 ESI =
``error_state_indicator``), byte 6 the length (0..8, 12, 16, 20, 24, 32, 48, 64) and 64 data
bytes at 24. Classical frames always use the 32-byte datagram.

Registered for python-can as interface ``kiwi_udp`` (entry point group ``can.interface``),
channel = the bus URL the ROS nodes take as ``can_interface``::

    python3 -m can.viewer -i kiwi_udp -c udp://239.255.0.1:30000
    bus = can.Bus(interface="kiwi_udp", channel="udp://239.255.0.1:30000")

With ``?bitrate=N`` the endpoint runs the same wire model as the C++ one (can_wire_model.py):
a frame is received when it has finished on a CAN wire of N bit/s, frames of all senders
(this endpoint's own included) contending by identifier; its timestamp is that end time.
``&dbitrate=D``: the data phase of FD frames with BRS at D bit/s.
"""

import errno
import ipaddress
import os
import select
import socket
import struct
import threading
import time
from typing import Dict, Optional, Tuple

import can

from kiwi_controller.can_wire_model import WireBus

DATAGRAM_SIZE = 32
FD_DATAGRAM_SIZE = 88
MAGIC = b"KCAN"
VERSION = 1
FD_VERSION = 2
FLAG_EXTENDED = 0x01
FLAG_RTR = 0x02
FLAG_ERROR = 0x04
FLAG_FD = 0x08
FLAG_BRS = 0x10
FLAG_ESI = 0x20
KNOWN_FLAGS = FLAG_EXTENDED | FLAG_RTR | FLAG_ERROR
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
SFF_MASK = 0x7FF
EFF_MASK = 0x1FFFFFFF
TRACKED_SENDERS = 32  # like UdpBusTransport: a fixed table of senders' last sequence numbers

# Linux's IP_MULTICAST_ALL (not exported by the socket module of every Python).
_IP_MULTICAST_ALL = getattr(socket, "IP_MULTICAST_ALL", 49)
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)
_TIMESPEC = struct.Struct("@qq")
# <magic 4s> <version B> <flags B> <dlc B> <reserved B> <sender Q> <sequence I> <id I> <data 8s>
_LAYOUT = struct.Struct("<4sBBBBQII8s")
_FD_LAYOUT = struct.Struct("<4sBBBBQII64s")


MIN_BITRATE_BPS, MAX_BITRATE_BPS = 10000, 1000000  # as kUdpBusMin/MaxBitrateBps
MAX_DATA_BITRATE_BPS = 8000000  # as kUdpBusMaxDataBitrateBps


def parse_bus_address(url: str) -> Tuple[str, int, int]:
    """'udp://239.X.Y.Z:PORT[?bitrate=N]' -> (group, port, bitrate_bps; 0 = no wire model);
    ValueError as parse_bus_address_fd."""
    group, port, bitrate, _ = parse_bus_address_fd(url)
    return group, port, bitrate


def parse_bus_address_fd(url: str) -> Tuple[str, int, int, int]:
    """'udp://239.X.Y.Z:PORT[?bitrate=N[&dbitrate=D]]' -> (group, port, bitrate_bps,
    data_bitrate_bps; 0 = none); ValueError with the C++ factory's message (parseUdpBusUrl),
    checked in the same order."""
    def fail(reason: str) -> ValueError:
        return ValueError(f"can_interface '{url}': {reason}")

    scheme = "udp://"
    if not isinstance(url, str) or not url.startswith(scheme):
        raise fail("expected udp://239.X.Y.Z:PORT")
    rest, question, options = url[len(scheme):].partition("?")
    host, colon, port_text = rest.rpartition(":")
    if not colon:
        raise fail("missing :PORT (expected udp://239.X.Y.Z:PORT)")
    try:
        group = ipaddress.IPv4Address(host)
    except ValueError:
        raise fail(f"'{host}' is not a dotted IPv4 address") from None
    if int(group) >> 24 != 239:
        raise fail("not a multicast group in 239.0.0.0/8")
    if not port_text.isdigit() or len(port_text) > 5 or not 1 <= int(port_text) <= 65535:
        raise fail(f"port '{port_text}' is not a number in 1..65535")
    bitrate = data_bitrate = 0
    have_bitrate = have_data_bitrate = False
    data_text = ""
    if question:
        span = f"{MIN_BITRATE_BPS}..{MAX_BITRATE_BPS}"
        data_span = f"bitrate..{MAX_DATA_BITRATE_BPS}"
        for option in options.split("&"):
            key, equals, value = option.partition("=")
            if key not in ("bitrate", "dbitrate") or not equals:
                raise fail(f"unknown option '{option}' (expected ?bitrate=N with N in {span} bit/s)")
            if have_data_bitrate if key == "dbitrate" else have_bitrate:
                raise fail(f"{key} given twice")
            digits = 0 < len(value) <= 7 and all(c in "0123456789" for c in value)
            if key == "dbitrate":
                if not digits or int(value) > MAX_DATA_BITRATE_BPS:
                    raise fail(f"dbitrate '{value}' is not a whole number of bit/s in {data_span}")
                data_bitrate, data_text, have_data_bitrate = int(value), value, True
            else:
                if not digits or not MIN_BITRATE_BPS <= int(value) <= MAX_BITRATE_BPS:
                    raise fail(f"bitrate '{value}' is not a whole number of bit/s in {span}")
                bitrate, have_bitrate = int(value), True
        if have_data_bitrate:
            if not have_bitrate:
                raise fail("dbitrate needs a bitrate (?bitrate=N&dbitrate=D)")
            if data_bitrate < bitrate:
                raise fail(f"dbitrate '{data_text}' is below the bitrate {bitrate} (expected D in {data_span})")
    return str(group), int(port_text), bitrate, data_bitrate


def parse_bus_url(url: str) -> Tuple[str, int]:
    """'udp://239.X.Y.Z:PORT[?bitrate=N]' -> (group, port); ValueError as parse_bus_address."""
    group, port, _ = parse_bus_address(url)
    return group, port


def frame_is_valid(can_id: int, flags: int, dlc: int) -> bool:
    """The C++ validateFrame(): what every kiwi transport accepts."""
    if dlc > 8 or flags & ~KNOWN_FLAGS:
        return False
    if flags & FLAG_ERROR and flags & ~FLAG_ERROR:
        return False  # a Linux error frame is its own kind: no EXT/RTR on it
    mask = EFF_MASK if flags & (FLAG_EXTENDED | FLAG_ERROR) else SFF_MASK
    return can_id & ~mask == 0


def fd_frame_is_valid(can_id: int, flags: int, length: int) -> bool:
    """The C++ isValidFdFrame() of an FD frame (FLAG_FD set): an FD length, no RTR, no error
    flag, id within 11 / 29 bits."""
    if not flags & FLAG_FD or flags & ~(FLAG_EXTENDED | FLAG_FD | FLAG_BRS | FLAG_ESI):
        return False
    if length not in FD_LENGTHS:
        return False
    return can_id & ~(EFF_MASK if flags & FLAG_EXTENDED else SFF_MASK) == 0


def encode_datagram(sender_id: int, sequence: int, can_id: int, flags: int, dlc: int, data: bytes) -> bytes:
    """The 32-byte datagram, or the 88-byte one for an FD frame (flags & FLAG_FD; dlc = length)."""
    if flags & FLAG_FD:
        return _FD_LAYOUT.pack(MAGIC, FD_VERSION, flags, dlc, 0, sender_id, sequence & 0xFFFFFFFF, can_id,
                               bytes(data[:dlc]).ljust(64, b"\0"))
    payload = b"" if flags & FLAG_RTR else bytes(data[:dlc])
    return _LAYOUT.pack(MAGIC, VERSION, flags, dlc, 0, sender_id, sequence & 0xFFFFFFFF, can_id,
                        payload.ljust(8, b"\0"))


def decode_datagram(datagram: bytes) -> Optional[Tuple[int, int, int, int, int, bytes]]:
    """-> (sender_id, sequence, can_id, flags, dlc, data) or None for a malformed datagram;
    an FD datagram's dlc is its length."""
    if len(datagram) == FD_DATAGRAM_SIZE:
        magic, version, flags, length, reserved, sender, sequence, can_id, data = _FD_LAYOUT.unpack(datagram)
        if magic != MAGIC or version != FD_VERSION or reserved != 0 or not fd_frame_is_valid(can_id, flags, length):
            return None
        return sender, sequence, can_id, flags, length, data[:length]
    if len(datagram) != DATAGRAM_SIZE:
        return None
    magic, version, flags, dlc, reserved, sender, sequence, can_id, data = _LAYOUT.unpack(datagram)
    if magic != MAGIC or version != VERSION or reserved != 0 or not frame_is_valid(can_id, flags, dlc):
        return None
    return sender, sequence, can_id, flags, dlc, b"" if flags & FLAG_RTR else data[:dlc]


def message_to_frame(msg: can.Message) -> Tuple[int, int, int, bytes]:
    """-> (can_id, flags, dlc, data); ValueError naming what the bus cannot carry."""
    if msg.is_fd:
        return _fd_message_to_frame(msg)
    if msg.bitrate_switch or msg.error_state_indicator:
        raise ValueError("kiwi_udp: bitrate_switch / error_state_indicator only exist on CAN FD frames (is_fd)")
    flags = (FLAG_EXTENDED if msg.is_extended_id else 0) | (FLAG_RTR if msg.is_remote_frame else 0)
    if msg.is_error_frame:
        flags = FLAG_ERROR
    data = bytes(msg.data or b"")
    dlc = msg.dlc if msg.dlc is not None else len(data)
    if not 0 <= dlc <= 8:
        raise ValueError(f"kiwi_udp: dlc {dlc} is not in 0..8")
    if not msg.is_remote_frame and not msg.is_error_frame and len(data) != dlc:
        raise ValueError(f"kiwi_udp: dlc {dlc} does not match the {len(data)} data bytes")
    if not frame_is_valid(msg.arbitration_id, flags, dlc):
        kind = "an extended" if flags & (FLAG_EXTENDED | FLAG_ERROR) else "a standard"
        raise ValueError(f"kiwi_udp: id 0x{msg.arbitration_id:X} is not {kind} CAN id")
    return msg.arbitration_id, flags, dlc, data.ljust(dlc, b"\0")[:dlc]


def _fd_message_to_frame(msg: can.Message) -> Tuple[int, int, int, bytes]:
    if msg.is_remote_frame or msg.is_error_frame:
        raise ValueError("kiwi_udp: CAN FD has no remote or error frames")
    data = bytes(msg.data or b"")
    if len(data) not in FD_LENGTHS:
        raise ValueError(f"kiwi_udp: length {len(data)} is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)")
    flags = (FLAG_FD | (FLAG_EXTENDED if msg.is_extended_id else 0) | (FLAG_BRS if msg.bitrate_switch else 0) |
             (FLAG_ESI if msg.error_state_indicator else 0))
    if not fd_frame_is_valid(msg.arbitration_id, flags, len(data)):
        kind = "an extended" if flags & FLAG_EXTENDED else "a standard"
        raise ValueError(f"kiwi_udp: id 0x{msg.arbitration_id:X} is not {kind} CAN id")
    return msg.arbitration_id, flags, len(data), data


class KiwiUdpBus(can.BusABC):
    """An endpoint on the userspace bus: every frame another endpoint sends reaches it.

    Like SocketCAN's defaults (and UdpBusTransport), an endpoint does not receive its own
    frames; ``receive_own_messages=True`` hands them back (``is_rx`` False), as python-can's
    socketcan interface does. Counters: ``frames_sent``, ``frames_received``,
    ``own_frames_dropped``, ``malformed_dropped``, ``sequence_gaps`` (datagrams missing in a
    sender's sequence, ``TRACKED_SENDERS`` senders tracked), ``wire_overflow_dropped`` (with
    ``?bitrate=``: frames the full wire-model queue refused).
    """

    def __init__(self, channel: str, can_filters=None, receive_own_messages: bool = False, **kwargs):
        group, port, bitrate, data_bitrate = parse_bus_address_fd(channel)
        self.channel = channel
        self.bitrate_bps = bitrate
        self.data_bitrate_bps = data_bitrate
        # With a bitrate every datagram, our own too, enters the wire model (kCapacity frames).
        self._wire = WireBus(bitrate, data_bitrate_bps=data_bitrate) if bitrate else None
        self._group_port = (group, port)
        self._receive_own = bool(receive_own_messages)
        # 0 marks an unused sender slot in UdpBusTransport: never use it as our id.
        self.sender_id = 0
        while self.sender_id == 0:
            self.sender_id = int.from_bytes(os.urandom(8), "little")
        self._sequence = 0
        # python-can sends from several threads (periodic tasks, canopen's notifier): one
        # sequence number per datagram, in sending order.
        self._send_lock = threading.Lock()
        self._last_sequence: Dict[int, int] = {}
        self.frames_sent = 0
        self.frames_received = 0
        self.own_frames_dropped = 0
        self.malformed_dropped = 0
        self.sequence_gaps = 0
        self._socket = self._open_socket(channel, group, port, timestamps=bool(bitrate))
        # Wall clock − monotonic clock, read once: the wire model's frame times (monotonic) become
        # message timestamps with their exact spacing (two reads per message would add their jitter).
        self._wall_minus_mono_ns = time.time_ns() - time.monotonic_ns()
        self.channel_info = f"{channel} (kiwi userspace CAN bus on lo, sender {self.sender_id:016x})"
        super().__init__(channel=channel, can_filters=can_filters, **kwargs)

    @staticmethod
    def _open_socket(url: str, group: str, port: int, timestamps: bool = False) -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        step = "socket options"
        try:
            # Several processes (and endpoints) share one group:port.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
            step = "bind"
            # Bound to the group, not INADDR_ANY: unicast to the port and other groups stay out.
            sock.bind((group, port))
            step = "joining the group on 127.0.0.1"
            loopback = socket.inet_aton("127.0.0.1")
            membership = struct.pack("4s4si", socket.inet_aton(group), loopback, 0)  # ip_mreqn
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
            step = "IP_MULTICAST_IF 127.0.0.1"
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, loopback)
            step = "multicast options"
            # Loop on (the other endpoints are on this host), TTL 0 (nothing reaches a wire),
            # only the group joined here.
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
            sock.setsockopt(socket.IPPROTO_IP, _IP_MULTICAST_ALL, 0)
            if timestamps:
                step = "SO_TIMESTAMPNS"
                # The kernel's arrival stamp: a frame read late still entered the bus when sent.
                sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
            sock.setblocking(False)
        except OSError as error:
            sock.close()
            raise can.CanInitializationError(f"can_interface '{url}': {step}: {error.strerror}") from None
        return sock

    @property
    def wire_overflow_dropped(self) -> int:
        """Frames the wire model refused because its queue was full (0 without ?bitrate=)."""
        return self._wire.overflow_dropped if self._wire is not None else 0

    def fileno(self) -> int:
        return self._socket.fileno()

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        can_id, flags, dlc, data = message_to_frame(msg)
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._send_lock:
            datagram = encode_datagram(self.sender_id, self._sequence, can_id, flags, dlc, data)
            while True:
                try:
                    self._socket.sendto(datagram, self._group_port)
                    break
                except BlockingIOError:
                    remaining = None if deadline is None else deadline - time.monotonic()
                    if remaining is not None and remaining <= 0:
                        raise can.CanOperationError("kiwi_udp: send buffer full", errno.EAGAIN) from None
                    select.select([], [self._socket], [], remaining)
                except OSError as error:
                    raise can.CanOperationError(f"kiwi_udp: sendto: {error.strerror}", error.errno) from None
            self._sequence = (self._sequence + 1) & 0xFFFFFFFF
            self.frames_sent += 1

    def _track_sequence(self, sender: int, sequence: int) -> None:
        last = self._last_sequence.get(sender)
        if last is None:
            if len(self._last_sequence) < TRACKED_SENDERS:
                self._last_sequence[sender] = sequence
            return
        missing = (sequence - last - 1) & 0xFFFFFFFF
        # A huge jump is a reordered or repeated datagram, not ~4e9 lost ones.
        if 0 < missing < (1 << 31):
            self.sequence_gaps += missing
        self._last_sequence[sender] = sequence

    def _make_message(self, stamp: float, can_id: int, flags: int, dlc: int, data: bytes, own: bool) -> can.Message:
        # channel None: log writers put their default interface name (python-can's
        # .log writer: vcan0), which canplayer and log2asc take; the URL is too long
        # for their 21-character device field.
        return can.Message(timestamp=stamp, arbitration_id=can_id,
                           is_extended_id=bool(flags & FLAG_EXTENDED),
                           is_remote_frame=bool(flags & FLAG_RTR),
                           is_error_frame=bool(flags & FLAG_ERROR),
                           is_fd=bool(flags & FLAG_FD), bitrate_switch=bool(flags & FLAG_BRS),
                           error_state_indicator=bool(flags & FLAG_ESI),
                           dlc=dlc, data=data, is_rx=not own, channel=None)

    def _decode_counted(self, datagram: bytes):
        """decode_datagram, counting a malformed datagram."""
        decoded = decode_datagram(datagram)
        if decoded is None:
            self.malformed_dropped += 1
        return decoded

    def _drain_into_wire(self) -> None:
        """Every datagram waiting in the socket, offered to the wire model at its arrival."""
        wall_minus_mono = self._wall_minus_mono_ns
        while True:
            try:
                datagram, ancillary, _, _ = self._socket.recvmsg(FD_DATAGRAM_SIZE + 1, socket.CMSG_SPACE(_TIMESPEC.size))
            except BlockingIOError:
                return
            except OSError as error:
                raise can.CanOperationError(f"kiwi_udp: recv: {error.strerror}", error.errno) from None
            arrival_ns = time.monotonic_ns()
            for level, kind, payload in ancillary:
                if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(payload) >= _TIMESPEC.size:
                    seconds, nanoseconds = _TIMESPEC.unpack(payload[:_TIMESPEC.size])
                    arrival_ns = min(arrival_ns, seconds * 1000000000 + nanoseconds - wall_minus_mono)
            decoded = self._decode_counted(datagram)
            if decoded is None:
                continue
            sender, sequence, can_id, flags, dlc, data = decoded
            own = sender == self.sender_id
            if not own:
                self._track_sequence(sender, sequence)
            self._wire.offer((can_id, flags, dlc, data), can_id, flags, dlc, arrival_ns, sender, own)

    def _recv_on_wire(self, timeout: Optional[float]) -> Tuple[Optional[can.Message], bool]:
        deadline_ns = None if timeout is None else time.monotonic_ns() + int(timeout * 1e9)
        while True:
            self._drain_into_wire()
            now_ns = time.monotonic_ns()
            self._wire.advance(now_ns)
            entry = self._wire.pop_due(now_ns)
            while entry is not None:
                if entry.own and not self._receive_own:
                    self.own_frames_dropped += 1
                    entry = self._wire.pop_due(now_ns)
                    continue
                if not entry.own:
                    self.frames_received += 1
                can_id, flags, dlc, data = entry.frame
                stamp = (entry.end_ns + self._wall_minus_mono_ns) / 1e9
                return self._make_message(stamp, can_id, flags, dlc, data, entry.own), False
            wait_ns = self._wire.next_event_ns() - now_ns
            if deadline_ns is not None:
                if now_ns >= deadline_ns:
                    return None, False
                wait_ns = min(wait_ns, deadline_ns - now_ns)
            select.select([self._socket], [], [], None if wait_ns > 10**15 else max(wait_ns, 0) / 1e9)

    def _recv_internal(self, timeout: Optional[float]) -> Tuple[Optional[can.Message], bool]:
        if self._wire is not None:
            return self._recv_on_wire(timeout)
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                # One byte more than a datagram: a longer one shows as the wrong size.
                datagram = self._socket.recv(FD_DATAGRAM_SIZE + 1)
            except BlockingIOError:
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return None, False
                readable, _, _ = select.select([self._socket], [], [], remaining)
                if not readable:
                    return None, False
                continue
            except OSError as error:
                raise can.CanOperationError(f"kiwi_udp: recv: {error.strerror}", error.errno) from None
            stamp = time.time()
            decoded = self._decode_counted(datagram)
            if decoded is None:
                continue
            sender, sequence, can_id, flags, dlc, data = decoded
            own = sender == self.sender_id
            if own and not self._receive_own:
                self.own_frames_dropped += 1
                continue
            if not own:
                self._track_sequence(sender, sequence)
                self.frames_received += 1
            return self._make_message(stamp, can_id, flags, dlc, data, own), False

    def shutdown(self) -> None:
        super().shutdown()
        self._socket.close()

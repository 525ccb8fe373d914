#!/usr/bin/python3
"""The python-can interface `kiwi_udp` (python/kiwi_controller/can_udp_bus.py) on the userspace
bus, against the C++ UdpBusTransport (kiwi_test_udp_bus_echo, test/can/udp_bus_echo.cpp: it
echoes every frame, answers 0x7E4 with its counters as 0x7E6, and beacons 0x7E5 until it has
heard a frame), and python-can's own tools on the bus:

  entry point   can.Bus(interface="kiwi_udp") finds the class through the can.interface entry point
  round trip    11/29-bit, dlc 0..8, RTR dlc 0..8, an error frame: sent here, decoded and re-sent
                by C++, equal (id, flags, dlc, data); C++ counts 0 malformed, 0 sequence gaps
  malformed     7 bad datagrams (size, magic, version, reserved, dlc, flags, id) dropped and counted
                on both sides, the good one among them delivered
  sequence      a sender skipping 3 sequence numbers: 3 gaps counted here and in C++
  own frames    not received by the sender (counted), received by another endpoint; with
                receive_own_messages they come back with is_rx False
  CAN FD        every FD length, 11/29-bit, BRS and ESI: sent here as is_fd messages, re-sent by
                C++ (receiveFd/sendFd), equal; mixed with classical frames in order; the FD
                frame bits and times of can_wire_model.py equal to the C++ model's hand-computed ones
  bad input     an FD length of 9, an FD remote frame, BRS without FD, dlc 9, a standard id above
                0x7FF, dlc != data length, a bad URL (dbitrate's too): one line each, nothing sent
  can.logger    `python3 -m can.logger -i kiwi_udp` writes a .log that log2asc converts (the
                frames' count, ids and data) and canplayer replays onto vcan0 (in the qemu VM of
                tools/vcan_vm when this kernel has no CAN): candump sees the same frames
  can.viewer    `python3 -m can.viewer -i kiwi_udp` in a pseudo-terminal shows the frames' ids
"""
import os
import pty
import re
import select
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import unittest

import can
import rospy
import rostest

from kiwi_controller import can_udp_bus, can_wire_model
from kiwi_controller.can_udp_bus import KiwiUdpBus, encode_datagram, parse_bus_url

PKG = "kiwi_controller"
STATS_REQUEST, BEACON, STATS_REPLY = 0x7E4, 0x7E5, 0x7E6


def frames_under_test():
    frames = []
    for dlc in range(9):
        data = bytes((0x11 * (k + 1) + dlc) & 0xFF for k in range(dlc))
        frames.append(can.Message(arbitration_id=0x100 + dlc, is_extended_id=False, data=data))
        frames.append(can.Message(arbitration_id=0x18DAF100 + dlc, is_extended_id=True, data=data))
        frames.append(can.Message(arbitration_id=0x600 + dlc, is_extended_id=False, is_remote_frame=True, dlc=dlc))
    frames.append(can.Message(arbitration_id=0x000, is_extended_id=False, data=b"\x01\x00"))  # NMT start all
    frames.append(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\xff" * 8))
    frames.append(can.Message(arbitration_id=0x1FFFFFFF, is_extended_id=True, is_remote_frame=True, dlc=4))
    frames.append(can.Message(arbitration_id=0x40, is_error_frame=True, is_extended_id=False, dlc=8,
                              data=bytes(range(8))))  # CAN_ERR_BUSOFF class
    return frames


def same_frame(a, b):
    return (a.arbitration_id == b.arbitration_id and a.is_extended_id == b.is_extended_id
            and a.is_remote_frame == b.is_remote_frame and a.is_error_frame == b.is_error_frame
            and a.is_fd == b.is_fd and a.bitrate_switch == b.bitrate_switch
            and a.error_state_indicator == b.error_state_indicator
            and a.dlc == b.dlc and bytes(a.data) == bytes(b.data))


def fd_frames_under_test():
    frames = []
    for length in can_udp_bus.FD_LENGTHS:
        data = bytes((0x2B * (k + 1) + length) & 0xFF for k in range(length))
        frames.append(can.Message(arbitration_id=0x100 + length, is_extended_id=False, is_fd=True,
                                  bitrate_switch=True, data=data))
        frames.append(can.Message(arbitration_id=0x18DA0000 + length, is_extended_id=True, is_fd=True, data=data))
        frames.append(can.Message(arbitration_id=0x700, is_extended_id=False, is_fd=True, bitrate_switch=True,
                                  error_state_indicator=True, data=data))
    return frames


def describe(msg):
    text = "0x%X ext=%d rtr=%d err=%d dlc=%d %s" % (msg.arbitration_id, msg.is_extended_id, msg.is_remote_frame,
                                                     msg.is_error_frame, msg.dlc, bytes(msg.data).hex())
    if msg.is_fd or msg.bitrate_switch or msg.error_state_indicator:
        text += " fd=%d brs=%d esi=%d" % (msg.is_fd, msg.bitrate_switch, msg.error_state_indicator)
    return text


class KiwiUdpBusTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("kiwi_udp_bus_test", anonymous=True)
        cls.url = rospy.get_param("~bus")
        cls.bus = can.Bus(interface="kiwi_udp", channel=cls.url)
        deadline = time.monotonic() + 10.0
        beacon = None
        while beacon is None and time.monotonic() < deadline:
            msg = cls.bus.recv(0.2)
            if msg is not None and msg.arbitration_id == BEACON and not msg.is_extended_id:
                beacon = msg
        if beacon is None:
            raise AssertionError("no beacon 0x7E5 from kiwi_test_udp_bus_echo on %s within 10 s" % cls.url)
        # A frame from us ends the beacons.
        cls.bus.send(can.Message(arbitration_id=0x7E3, is_extended_id=False, data=b""))
        cls.drain(cls.bus, 0.2)
        cls.raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        cls.raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        cls.raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        cls.raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)

    @classmethod
    def tearDownClass(cls):
        cls.bus.shutdown()
        cls.raw.close()

    @staticmethod
    def drain(bus, seconds=0.1):
        """Reads until the bus has been quiet for `seconds` (at most 3 s)."""
        deadline = time.monotonic() + 3.0
        while bus.recv(seconds) is not None and time.monotonic() < deadline:
            pass

    def receive_except_beacons(self, bus, count, timeout_s=3.0):
        got = []
        deadline = time.monotonic() + timeout_s
        while len(got) < count and time.monotonic() < deadline:
            msg = bus.recv(0.1)
            if msg is not None and not (msg.arbitration_id == BEACON and not msg.is_extended_id):
                got.append(msg)
        return got

    def cpp_stats(self):
        """(malformed_dropped, sequence_gaps, frames_received) of the C++ endpoint."""
        self.drain(self.bus, 0.05)
        self.bus.send(can.Message(arbitration_id=STATS_REQUEST, is_extended_id=False, data=b""))
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            msg = self.bus.recv(0.1)
            if msg is not None and msg.arbitration_id == STATS_REPLY and not msg.is_extended_id:
                self.assertEqual(msg.dlc, 8)
                return struct.unpack("<HHI", bytes(msg.data))
        self.fail("no 0x7E6 counters reply from kiwi_test_udp_bus_echo")

    def send_raw(self, datagram):
        group, port = parse_bus_url(self.url)
        self.raw.sendto(datagram, (group, port))

    def test_entry_point(self):
        self.assertEqual(can.interfaces.BACKENDS.get("kiwi_udp"), ("kiwi_controller.can_udp_bus", "KiwiUdpBus"))
        self.assertIsInstance(self.bus, KiwiUdpBus)
        self.assertTrue(self.bus.channel_info.startswith(self.url + " (kiwi userspace CAN bus on lo, sender "),
                        self.bus.channel_info)
        self.assertEqual(self.bus.channel, self.url)

    def test_round_trip_with_cpp(self):
        malformed0, gaps0, received0 = self.cpp_stats()
        frames = frames_under_test()
        self.assertEqual(len(frames), 31)
        sent0, gaps_here0, malformed_here0 = self.bus.frames_sent, self.bus.sequence_gaps, self.bus.malformed_dropped
        for msg in frames:
            self.bus.send(msg)
        echoes = self.receive_except_beacons(self.bus, len(frames))
        self.assertEqual(len(echoes), len(frames), "echoes: %s" % [describe(m) for m in echoes])
        for sent, echo in zip(frames, echoes):
            self.assertTrue(same_frame(sent, echo), "sent %s, C++ echoed %s" % (describe(sent), describe(echo)))
            self.assertTrue(echo.is_rx)
            self.assertIsNone(echo.channel)
        self.assertEqual(self.bus.frames_sent - sent0, len(frames))
        malformed1, gaps1, received1 = self.cpp_stats()
        self.assertEqual(malformed1 - malformed0, 0)
        self.assertEqual(gaps1 - gaps0, 0, "the C++ endpoint saw gaps in our sequence numbers")
        self.assertEqual(received1 - received0, len(frames) + 1)  # + the counters request
        self.assertEqual(self.bus.sequence_gaps - gaps_here0, 0)
        self.assertEqual(self.bus.malformed_dropped - malformed_here0, 0)

    def test_fd_round_trip_with_cpp(self):
        self.drain(self.bus)
        malformed0, gaps0, received0 = self.cpp_stats()
        frames = fd_frames_under_test()
        self.assertEqual(len(frames), 48)
        # Mixed with classical frames: one after every FD frame.
        mixed = []
        for k, msg in enumerate(frames):
            mixed.append(msg)
            mixed.append(can.Message(arbitration_id=0x600 + k, is_extended_id=False, data=bytes([k] * (k % 9))))
        for msg in mixed:
            self.bus.send(msg)
        echoes = self.receive_except_beacons(self.bus, len(mixed))
        self.assertEqual(len(echoes), len(mixed), "echoes: %s" % [describe(m) for m in echoes])
        for sent, echo in zip(mixed, echoes):
            self.assertTrue(same_frame(sent, echo), "sent %s, C++ echoed %s" % (describe(sent), describe(echo)))
        malformed1, gaps1, received1 = self.cpp_stats()
        self.assertEqual(malformed1 - malformed0, 0)
        self.assertEqual(gaps1 - gaps0, 0)
        self.assertEqual(received1 - received0, len(mixed) + 1)  # + the counters request
        # The FD datagram as the C++ side defines it (udp_bus_transport.h).
        datagram = encode_datagram(1, 2, 0x123, can_udp_bus.FLAG_FD | can_udp_bus.FLAG_BRS, 12, bytes(range(12)))
        self.assertEqual(len(datagram), 88)
        self.assertEqual(datagram[4:8], bytes([2, 0x18, 12, 0]))
        self.assertEqual(datagram[24:36], bytes(range(12)))
        self.assertEqual(datagram[36:], bytes(52))

    def test_fd_wire_model(self):
        """The FD frame bits and times of can_wire_model.py: the C++ model's hand-computed numbers
        (test/can/can_fd_test.cpp)."""
        bits = can_wire_model.fd_frame_bits
        self.assertEqual([bits(n, False, True) for n in (0, 8, 12, 16, 20, 64)],
                         [(33, 34), (33, 114), (33, 154), (33, 194), (33, 239), (33, 679)])
        self.assertEqual(bits(64, False, False), (712, 0))
        self.assertEqual(bits(64, True, True), (57, 679))
        self.assertEqual(bits(0, False, True, False), (30, 32))
        self.assertEqual(can_wire_model.frame_time_ns(bits(64, False, True), 500000, 2000000), 405500)
        self.assertEqual(can_wire_model.frame_time_ns(bits(8, False, True), 500000, 2000000), 123000)
        self.assertEqual(can_wire_model.frame_time_ns(bits(64, False, True), 1000000, 8000000), 117875)
        wire = can_wire_model.WireBus(500000, data_bitrate_bps=2000000)
        wire.offer("fd", 0x200, can_wire_model.FLAG_FD | can_wire_model.FLAG_BRS, 64, 0, 1)
        wire.offer("classic", 0x100, 0, 8, 0, 2)
        wire.advance(10 ** 9)
        first, second = wire.pop_due(10 ** 9), wire.pop_due(10 ** 9)
        self.assertEqual((first.frame, first.end_ns), ("classic", 270000))
        self.assertEqual((second.frame, second.end_ns), ("fd", 675500))
        fd_bus = can.Bus(interface="kiwi_udp", channel=self.url + "?bitrate=500000&dbitrate=2000000")
        try:
            self.assertEqual((fd_bus.bitrate_bps, fd_bus.data_bitrate_bps), (500000, 2000000))
        finally:
            fd_bus.shutdown()

    def test_malformed_datagrams_dropped(self):
        sender = 0x0123456789ABCDEF
        good = encode_datagram(sender, 7, 0x321, 0, 2, b"\xaa\xbb")
        bad = [
            good[:31],                                      # size 31
            good + b"\0",                                   # size 33
            b"KCAX" + good[4:],                             # magic
            good[:4] + b"\x02" + good[5:],                  # version 2
            good[:7] + b"\x01" + good[8:],                  # reserved byte
            good[:6] + b"\x09" + good[7:],                  # dlc 9
            good[:5] + b"\x08" + good[6:],                  # unknown flag bit
        ]
        bad.append(encode_datagram(sender, 8, 0x800, 0, 0, b""))  # standard id above 0x7FF
        self.assertEqual(len(bad), 8)
        self.drain(self.bus)
        malformed0, _, received0 = self.cpp_stats()
        here0 = self.bus.malformed_dropped
        for datagram in bad:
            self.send_raw(datagram)
        self.send_raw(encode_datagram(sender, 9, 0x321, 0, 2, b"\xaa\xbb"))
        got = self.receive_except_beacons(self.bus, 3, timeout_s=1.5)
        # The good datagram from the raw sender, then the C++ echo of it: nothing else.
        self.assertEqual([describe(m) for m in got], ["0x321 ext=0 rtr=0 err=0 dlc=2 aabb"] * 2)
        self.assertEqual(self.bus.malformed_dropped - here0, 8)
        malformed1, _, received1 = self.cpp_stats()
        self.assertEqual(malformed1 - malformed0, 8)
        self.assertEqual(received1 - received0, 2)  # the good datagram + the counters request

    def test_sequence_gaps_counted(self):
        sender = 0x0FEDCBA987654321
        self.drain(self.bus)
        _, gaps0, _ = self.cpp_stats()
        here0 = self.bus.sequence_gaps
        for sequence in (100, 101, 105):
            self.send_raw(encode_datagram(sender, sequence, 0x0AB, 0, 1, bytes([sequence])))
        got = self.receive_except_beacons(self.bus, 6)
        self.assertEqual(len(got), 6)
        self.assertEqual(self.bus.sequence_gaps - here0, 3)
        _, gaps1, _ = self.cpp_stats()
        self.assertEqual(gaps1 - gaps0, 3)
        # Wrap-around is not a gap: 0xFFFFFFFF then 0.
        wrap_sender = 0x1111222233334444
        for sequence in (0xFFFFFFFF, 0):
            self.send_raw(encode_datagram(wrap_sender, sequence, 0x0AC, 0, 0, b""))
        self.assertEqual(len(self.receive_except_beacons(self.bus, 4)), 4)
        self.assertEqual(self.bus.sequence_gaps - here0, 3)

    def test_own_frames(self):
        a = can.Bus(interface="kiwi_udp", channel=self.url)
        b = can.Bus(interface="kiwi_udp", channel=self.url)
        own = can.Bus(interface="kiwi_udp", channel=self.url, receive_own_messages=True)
        try:
            self.assertNotEqual(a.sender_id, b.sender_id)
            self.drain(a, 0.05)
            self.drain(b, 0.05)
            a.send(can.Message(arbitration_id=0x5A5, is_extended_id=False, data=b"\x01"))
            from_b = self.receive_except_beacons(b, 2)  # a's frame and the C++ echo of it
            self.assertEqual([m.arbitration_id for m in from_b], [0x5A5, 0x5A5])
            from_a = self.receive_except_beacons(a, 2)
            self.assertEqual(len(from_a), 1, "a received its own frame: %s" % [describe(m) for m in from_a])
            self.assertEqual(a.own_frames_dropped, 1)
            self.drain(own, 0.05)
            own.send(can.Message(arbitration_id=0x5A6, is_extended_id=False, data=b"\x02"))
            back = self.receive_except_beacons(own, 2)
            self.assertEqual(sorted((m.arbitration_id, m.is_rx) for m in back), [(0x5A6, False), (0x5A6, True)])
        finally:
            for bus in (a, b, own):
                bus.shutdown()

    def test_bad_input(self):
        self.drain(self.bus)
        _, _, received0 = self.cpp_stats()
        sent0 = self.bus.frames_sent
        cases = [
            (can.Message(arbitration_id=0x10, is_extended_id=False, is_fd=True, data=b"\0" * 9),
             "kiwi_udp: length 9 is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)"),
            (can.Message(arbitration_id=0x10, is_extended_id=False, is_fd=True, is_remote_frame=True, dlc=8),
             "kiwi_udp: CAN FD has no remote or error frames"),
            (can.Message(arbitration_id=0x10, is_extended_id=False, bitrate_switch=True, data=b"\0" * 8),
             "kiwi_udp: bitrate_switch / error_state_indicator only exist on CAN FD frames (is_fd)"),
            (can.Message(arbitration_id=0x800, is_extended_id=False, is_fd=True, data=b"\0" * 12),
             "kiwi_udp: id 0x800 is not a standard CAN id"),
            (can.Message(arbitration_id=0x10, is_extended_id=False, dlc=9, is_remote_frame=True),
             "kiwi_udp: dlc 9 is not in 0..8"),
            (can.Message(arbitration_id=0x800, is_extended_id=False, data=b""),
             "kiwi_udp: id 0x800 is not a standard CAN id"),
            (can.Message(arbitration_id=0x20000000, is_extended_id=True, data=b""),
             "kiwi_udp: id 0x20000000 is not an extended CAN id"),
            (can.Message(arbitration_id=0x10, is_extended_id=False, dlc=3, data=b"\x01"),
             "kiwi_udp: dlc 3 does not match the 1 data bytes"),
        ]
        for msg, text in cases:
            with self.assertRaises(ValueError) as caught:
                self.bus.send(msg)
            self.assertEqual(str(caught.exception), text)
        self.assertEqual(self.bus.frames_sent, sent0)
        _, _, received1 = self.cpp_stats()
        self.assertEqual(received1 - received0, 1)  # the counters request only
        for url, text in [
            ("udp://1.2.3.4:5", "can_interface 'udp://1.2.3.4:5': not a multicast group in 239.0.0.0/8"),
            ("udp://239.1.2.3", "can_interface 'udp://239.1.2.3': missing :PORT (expected udp://239.X.Y.Z:PORT)"),
            ("udp://239.1.2.3:0", "can_interface 'udp://239.1.2.3:0': port '0' is not a number in 1..65535"),
            ("udp://239.1.2:7", "can_interface 'udp://239.1.2:7': '239.1.2' is not a dotted IPv4 address"),
            ("can0", "can_interface 'can0': expected udp://239.X.Y.Z:PORT"),
            ("udp://239.1.2.3:30000?bitrate=abc",
             "can_interface 'udp://239.1.2.3:30000?bitrate=abc': bitrate 'abc' is not a whole number of bit/s in "
             "10000..1000000"),
            ("udp://239.1.2.3:30000?bitrate=9999",
             "can_interface 'udp://239.1.2.3:30000?bitrate=9999': bitrate '9999' is not a whole number of bit/s in "
             "10000..1000000"),
            ("udp://239.1.2.3:30000?rate=125000",
             "can_interface 'udp://239.1.2.3:30000?rate=125000': unknown option 'rate=125000' (expected ?bitrate=N "
             "with N in 10000..1000000 bit/s)"),
            ("udp://239.1.2.3:30000?bitrate=125000&bitrate=250000",
             "can_interface 'udp://239.1.2.3:30000?bitrate=125000&bitrate=250000': bitrate given twice"),
            ("udp://239.1.2.3:30000?dbitrate=2000000",
             "can_interface 'udp://239.1.2.3:30000?dbitrate=2000000': dbitrate needs a bitrate (?bitrate=N&dbitrate=D)"),
            ("udp://239.1.2.3:30000?bitrate=500000&dbitrate=250000",
             "can_interface 'udp://239.1.2.3:30000?bitrate=500000&dbitrate=250000': dbitrate '250000' is below the "
             "bitrate 500000 (expected D in bitrate..8000000)"),
            ("udp://239.1.2.3:30000?bitrate=500000&dbitrate=8000001",
             "can_interface 'udp://239.1.2.3:30000?bitrate=500000&dbitrate=8000001': dbitrate '8000001' is not a "
             "whole number of bit/s in bitrate..8000000"),
        ]:
            with self.assertRaises(ValueError) as caught:
                can.Bus(interface="kiwi_udp", channel=url)
            self.assertEqual(str(caught.exception), text)

    def test_bitrate_wire_model(self):
        """?bitrate=125000: frames arrive when a 125 kbit/s wire would deliver them. A burst
        of 8-byte standard frames from one sender comes 135 bits = 1080 us apart; a frame
        offered while the bus is busy loses to a lower id from another sender, even if that
        sender's frame came later; the sender's own frames contend and are dropped."""
        self.assertEqual(can_wire_model.classic_frame_bits(8, False), 135)
        self.assertEqual(can_wire_model.classic_frame_bits(8, True), 160)
        self.assertEqual(can_wire_model.classic_frame_bits(0, False), 55)
        self.assertLess(can_wire_model.arbitration_key(0x123, 0),
                        can_wire_model.arbitration_key(0x123 << 18, can_wire_model.FLAG_EXTENDED))
        self.assertLess(can_wire_model.arbitration_key(0x123, 0),
                        can_wire_model.arbitration_key(0x123, can_wire_model.FLAG_RTR))
        wired = can.Bus(interface="kiwi_udp", channel=self.url + "?bitrate=125000")
        try:
            self.assertEqual(wired.bitrate_bps, 125000)
            self.drain(wired, 0.2)
            burst = [can.Message(arbitration_id=0x200 + k, is_extended_id=False, data=bytes([k] * 8))
                     for k in range(20)]
            for msg in burst:
                self.bus.send(msg)
            got = self.receive_except_beacons(wired, 40)  # the burst and the echo's copy of it
            got = [m for m in got if 0x200 <= m.arbitration_id < 0x214]
            self.assertEqual(len(got), 40, [describe(m) for m in got])
            # The echo sends each frame back when it has read it, so the copies interleave;
            # every gap between two deliveries is at least one 8-byte frame's wire time.
            gaps_us = [(b.timestamp - a.timestamp) * 1e6 for a, b in zip(got, got[1:])]
            self.assertGreaterEqual(min(gaps_us), 1080.0 - 2.0, gaps_us)
            self.assertGreaterEqual((got[-1].timestamp - got[0].timestamp) * 1e6, 39 * 1080.0 - 40.0)
            self.assertEqual(got[0].arbitration_id, 0x200)
            self.assertEqual(sorted(m.arbitration_id for m in got), sorted(2 * [0x200 + k for k in range(20)]))

            # Arbitration: sender A's 0x500 occupies the wire, then A's 0x300 and B's 0x100
            # wait: B wins although A offered first.
            self.drain(wired, 0.2)
            group, port = parse_bus_url(self.url)
            for sender, seq, can_id in ((0xA1, 0, 0x500), (0xA1, 1, 0x300), (0xB2, 0, 0x100)):
                self.raw.sendto(encode_datagram(sender, seq, can_id, 0, 8, bytes(8)), (group, port))
            order = [m for m in self.receive_except_beacons(wired, 6) if m.arbitration_id in (0x500, 0x300, 0x100)]
            self.assertEqual([m.arbitration_id for m in order[:3]], [0x500, 0x100, 0x300])
            spacing_us = [round((b.timestamp - a.timestamp) * 1e6) for a, b in zip(order[:3], order[1:3])]
            self.assertEqual(spacing_us, [1080, 1080])

            # Own frames: on the wire, not delivered (counted), the others see them.
            self.drain(wired, 0.2)
            self.drain(self.bus, 0.2)
            own0 = wired.own_frames_dropped
            wired.send(can.Message(arbitration_id=0x321, is_extended_id=False, data=b"\x01"))
            seen = self.receive_except_beacons(self.bus, 1)
            self.assertEqual([m.arbitration_id for m in seen], [0x321])
            self.drain(wired, 0.1)
            self.assertEqual(wired.own_frames_dropped - own0, 1)
            self.assertEqual(wired.wire_overflow_dropped, 0)
        finally:
            wired.shutdown()

    def test_can_logger_file_read_by_log2asc_and_canplayer(self):
        with tempfile.TemporaryDirectory() as folder:
            log = os.path.join(folder, "bus.log")
            logger = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "kiwi_udp", "-c", self.url,
                                       "-f", log], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            try:
                first_line = logger.stdout.readline()
                self.assertIn("Connected to KiwiUdpBus: " + self.url, first_line)
                time.sleep(0.3)  # the logger's receive loop is running
                sent = [can.Message(arbitration_id=0x181, is_extended_id=False, data=bytes([1, 2, 3, 4, 5, 6, 7, 8])),
                        can.Message(arbitration_id=0x701, is_extended_id=False, data=b"\x7f"),
                        can.Message(arbitration_id=0x601, is_extended_id=False, is_remote_frame=True, dlc=0),
                        can.Message(arbitration_id=0x18DAF110, is_extended_id=True, data=b"\xde\xad"),
                        can.Message(arbitration_id=0x000, is_extended_id=False, data=b"\x01\x00")]
                for msg in sent:
                    self.bus.send(msg)
                self.assertEqual(len(self.receive_except_beacons(self.bus, len(sent))), len(sent))  # echoes
                time.sleep(0.3)
            finally:
                logger.send_signal(signal.SIGINT)
                out, _ = logger.communicate(timeout=10)
            self.assertEqual(logger.returncode, 0, out)
            with open(log) as f:
                lines = [line.rstrip("\n") for line in f if line.startswith("(")]
            # Ours (sent by another endpoint, so the logger receives them) and the C++ echoes,
            # interleaved in the kernel's order (two senders).
            expected = ["vcan0 181#0102030405060708 R", "vcan0 701#7F R", "vcan0 601#R R",
                        "vcan0 18DAF110#DEAD R", "vcan0 000#0100 R"]
            body = [re.sub(r"^\(\d+\.\d{6}\) ", "", line) for line in lines]
            self.assertEqual(sorted(body), sorted(expected * 2), "\n".join(lines))
            asc = os.path.join(folder, "bus.asc")
            converted = subprocess.run(["log2asc", "-I", log, "-O", asc, "vcan0"], capture_output=True, text=True)
            self.assertEqual(converted.returncode, 0, converted.stderr)
            with open(asc) as f:
                frames = [line.split() for line in f if re.match(r"^\s*\d+\.\d{6} 1 ", line)]
            self.assertEqual(len(frames), 10)
            # "<time> <channel> <id>[x] Rx d|r <dlc> <data...>"
            self.assertEqual(sorted(" ".join(f[2:]) for f in frames),
                             sorted(["181 Rx d 8 01 02 03 04 05 06 07 08", "701 Rx d 1 7F", "601 Rx r 0",
                                     "18DAF110x Rx d 2 DE AD", "0 Rx d 2 01 00"] * 2))
            # canplayer replays it onto vcan0 (here: inside the qemu VM with vcan, as the
            # SocketCAN test); candump -L on vcan0 sees the same frames in the log's order.
            replayed = os.path.join(folder, "replayed.log")
            replay = subprocess.run(["bash", os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                          "canplayer_replay.sh"), log, replayed],
                                    capture_output=True, text=True, timeout=200)
            print(replay.stdout.strip())
            self.assertEqual(replay.returncode, 0, replay.stdout + replay.stderr)
            with open(replayed) as f:
                dumped = [re.sub(r"^\(\d+\.\d{6}\) ", "", line.rstrip("\n")) for line in f if line.startswith("(")]
            self.assertEqual(dumped, [b[:-2] for b in body])  # without the " R" direction mark

    def test_can_viewer_shows_frames(self):
        pid, fd = pty.fork()
        if pid == 0:  # the viewer, in a pseudo-terminal of 100x30
            os.environ["TERM"] = "xterm"
            os.environ["LINES"], os.environ["COLUMNS"] = "30", "100"
            os.execv(sys.executable, [sys.executable, "-m", "can.viewer", "-i", "kiwi_udp", "-c", self.url])
        screen = b""
        status = None
        try:
            deadline = time.monotonic() + 15.0
            sent_at = None
            while time.monotonic() < deadline:
                readable, _, _ = select.select([fd], [], [], 0.1)
                if readable:
                    try:
                        screen += os.read(fd, 65536)
                    except OSError:
                        break
                if sent_at is None and b"Count" in screen:  # the header is drawn: the bus is open
                    time.sleep(0.3)
                    self.bus.send(can.Message(arbitration_id=0x2A1, is_extended_id=False, data=b"\x10\x20"))
                    self.bus.send(can.Message(arbitration_id=0x1ABCDE0, is_extended_id=True, data=b"\x30"))
                    sent_at = time.monotonic()
                if sent_at is not None and b"0x2A1" in screen and b"0x01ABCDE0" in screen:
                    break
            os.write(fd, b"q")
            quit_deadline = time.monotonic() + 5.0
            while status is None and time.monotonic() < quit_deadline:
                try:
                    readable, _, _ = select.select([fd], [], [], 0.1)
                    if readable:
                        screen += os.read(fd, 65536)
                except OSError:
                    pass
                done, code = os.waitpid(pid, os.WNOHANG)
                if done:
                    status = code
        finally:
            if status is None:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            os.close(fd)
        text = screen.decode("utf-8", "replace")
        self.assertIn("0x2A1", text)
        self.assertIn("0x01ABCDE0", text)
        self.assertIsNotNone(status, "can.viewer did not quit on 'q'")
        self.assertEqual(os.waitstatus_to_exitcode(status), 0)


if __name__ == "__main__":
    rostest.rosrun(PKG, "kiwi_udp_bus", KiwiUdpBusTest)

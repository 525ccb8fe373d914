#!/usr/bin/python3
"""CANopen conformance of kiwi_sim's three firmware amplifiers, with the PyPI `canopen` package
(pinned in scripts/pydeps.txt, from ~pydeps) as an independent master on the userspace bus
through the python-can interface kiwi_udp (docs/can_protocol.md "Commissioning with a standard
tool"). The cases run in their numbered order; each sets up the NMT state it needs.

  01 can.logger   python-can's logger on the bus: only heartbeats 0x701..0x703 of booted
                  amplifiers, every 100 ms; log2asc converts every frame
  02 scanner      NodeScanner.search() finds exactly nodes 1, 2, 3
  03 NMT          reset communication -> boot-up (0x00), then PRE-OPERATIONAL (0x7F); NMT start
                  -> OPERATIONAL (0x05), read from the heartbeats
  04 heartbeat    measured period 100 ms; writing 0x1017 = 250 -> 250 ms; back to 100
  05 0x1000       device type: CiA 402 (low 16 bits 0x0192)
  06 0x1018       identity readable (sub 0 >= 1, vendor id as the EDS says)
  07 EDS          canopen.import_od reads the EDS: the CiA 301/402 objects the drives use
  08 aborts       write to read-only 0x1000: 0x06010002; read of missing 0x5FFF: 0x06020000
  09 CiA 402      BaseNode402 takes node 1 to OPERATION ENABLED in csv (0x6060/0x6061 = 9,
                  CiA 402's code for cyclic synchronous velocity) and 0x606C follows 0x60FF
"""
import logging
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import rospy
import rostest

PKG = "kiwi_controller"
NODES = (1, 2, 3)
HEARTBEAT_STATES = {0x00: "BOOT-UP", 0x04: "STOPPED", 0x05: "OPERATIONAL", 0x7F: "PRE-OPERATIONAL"}
CSV_MODE, CSP_MODE = 9, 8  # CiA 402 0x6060: cyclic synchronous velocity, position


def import_pinned_canopen(pydeps):
    """canopen from the pinned folder scripts/setup.sh fills (not whatever else is on the path)."""
    if not os.path.isdir(os.path.join(pydeps, "canopen")):
        raise AssertionError("canopen not installed in ~pydeps '%s': run scripts/setup.sh "
                             "(pip --target, scripts/pydeps.txt)" % pydeps)
    sys.path.insert(0, pydeps)
    import canopen  # noqa: E402
    if not os.path.realpath(canopen.__file__).startswith(os.path.realpath(pydeps)):
        raise AssertionError("canopen imported from %s, not from ~pydeps %s" % (canopen.__file__, pydeps))
    return canopen


class QuietModeFallback(logging.Filter):
    """canopen logs this on every poll of 0x6061 by SDO (the drive maps it into no TPDO);
    its other warnings stay."""

    def filter(self, record):
        return "is not a configured TPDO, fallback to SDO" not in record.getMessage()


class HeartbeatLog:
    """(receive time, state byte) of every heartbeat per node."""

    def __init__(self, network):
        self.lock = threading.Lock()
        self.beats = {n: [] for n in NODES}
        for n in NODES:
            network.subscribe(0x700 + n, self.on_heartbeat)

    def on_heartbeat(self, can_id, data, timestamp):
        with self.lock:
            self.beats[can_id - 0x700].append((time.monotonic(), data[0] if data else None))

    def since(self, node, t0):
        with self.lock:
            return [b for b in self.beats[node] if b[0] >= t0]

    def wait_for_state(self, node, state, t0, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(b[1] == state for b in self.since(node, t0)):
                return True
            time.sleep(0.01)
        return False

    def median_period_s(self, node, t0, t1):
        times = [t for t, _ in self.since(node, t0) if t <= t1]
        intervals = [b - a for a, b in zip(times, times[1:])]
        return statistics.median(intervals) if len(intervals) >= 3 else None


class CanopenConformanceTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("canopen_conformance_test", anonymous=True)
        cls.url = rospy.get_param("~bus")
        cls.eds = rospy.get_param("~eds")
        cls.canopen = import_pinned_canopen(rospy.get_param("~pydeps"))
        logging.getLogger("canopen.profiles.p402").addFilter(QuietModeFallback())
        cls.network = cls.canopen.Network()
        cls.network.connect(interface="kiwi_udp", channel=cls.url)
        cls.heartbeats = HeartbeatLog(cls.network)
        cls.nodes = {n: cls.network.add_node(n) for n in NODES}  # no dictionary: raw SDO
        # The simulator is up when every amplifier's heartbeat comes.
        t0 = time.monotonic()
        deadline = t0 + 30.0
        while time.monotonic() < deadline and not all(cls.heartbeats.since(n, t0) for n in NODES):
            time.sleep(0.05)
        missing = [n for n in NODES if not cls.heartbeats.since(n, t0)]
        if missing:
            raise AssertionError("no heartbeat from node(s) %s on %s within 30 s" % (missing, cls.url))

    @classmethod
    def tearDownClass(cls):
        cls.network.sync.stop()
        cls.network.disconnect()

    # --- helpers -------------------------------------------------------------------------
    def nmt_all(self, command, expect_state, timeout_s=3.0):
        t0 = time.monotonic()
        self.network.nmt.state = command
        for n in NODES:
            self.assertTrue(self.heartbeats.wait_for_state(n, expect_state, t0, timeout_s),
                            "node %d: no heartbeat 0x%02X after NMT %s (got %s)" % (
                                n, expect_state, command, [b for _, b in self.heartbeats.since(n, t0)]))

    def sdo_u32(self, node, index, subindex=0):
        data = self.nodes[node].sdo.upload(index, subindex)
        self.assertEqual(len(data), 4, "0x%04X sub %d: %d bytes" % (index, subindex, len(data)))
        return int.from_bytes(data, "little")

    def use_node(self, node):
        """Puts `node` on the network in place of the one with its id (whose SDO client and
        heartbeat consumer are unsubscribed, so they do not take the new node's answers)."""
        if node.id in self.network:
            del self.network[node.id]
        self.network.add_node(node)

    def abort_code(self, call):
        with self.assertRaises(self.canopen.SdoAbortedError) as caught:
            call()
        return caught.exception.code

    # --- the cases -----------------------------------------------------------------------
    def test_01_can_logger_heartbeats_and_log2asc(self):
        self.nmt_all("RESET COMMUNICATION", 0x7F)  # booted, pre-operational: heartbeats only
        with tempfile.TemporaryDirectory() as folder:
            log = os.path.join(folder, "sim.log")
            logger = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "kiwi_udp", "-c", self.url,
                                       "-f", log], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            try:
                self.assertIn("Connected to KiwiUdpBus", logger.stdout.readline())
                time.sleep(1.6)
            finally:
                logger.send_signal(signal.SIGINT)
                out, _ = logger.communicate(timeout=10)
            self.assertEqual(logger.returncode, 0, out)
            with open(log) as f:
                lines = [line.split() for line in f if line.startswith("(")]
            by_id = {}
            for stamp, channel, frame, _direction in lines:
                self.assertEqual(channel, "vcan0")
                can_id, data = frame.split("#")
                self.assertEqual(data, "7F", "heartbeat of a pre-operational node: %s" % frame)
                by_id.setdefault(can_id, []).append(float(stamp.strip("()")))
            self.assertEqual(sorted(by_id), ["701", "702", "703"])
            for can_id, stamps in by_id.items():
                period = statistics.median(b - a for a, b in zip(stamps, stamps[1:]))
                self.assertAlmostEqual(period, 0.100, delta=0.015, msg="heartbeat %s period" % can_id)
            asc = os.path.join(folder, "sim.asc")
            converted = subprocess.run(["log2asc", "-I", log, "-O", asc, "vcan0"], capture_output=True, text=True)
            self.assertEqual(converted.returncode, 0, converted.stderr)
            with open(asc) as f:
                frames = [line.split() for line in f if re.match(r"^\s*\d+\.\d{6} 1 ", line)]
            self.assertEqual(len(frames), len(lines))
            self.assertEqual(sorted({f[2] for f in frames}), ["701", "702", "703"])
            self.assertTrue(all(f[3:] == ["Rx", "d", "1", "7F"] for f in frames), frames[:3])

    def test_02_scanner_finds_nodes_1_to_3(self):
        scanner = self.network.scanner
        scanner.reset()
        scanner.search()  # an SDO upload of 0x1000 to every node id 1..127
        time.sleep(1.0)   # answers and heartbeats (100 ms) are in
        self.assertEqual(sorted(scanner.nodes), [1, 2, 3])

    def test_03_nmt_preoperational_to_operational(self):
        t0 = time.monotonic()
        self.network.nmt.state = "RESET COMMUNICATION"
        for n in NODES:
            self.assertTrue(self.heartbeats.wait_for_state(n, 0x00, t0, 3.0), "node %d: no boot-up" % n)
            self.assertTrue(self.heartbeats.wait_for_state(n, 0x7F, t0, 3.0), "node %d: not pre-op" % n)
            # canopen's own view, from the next heartbeat
            self.assertEqual(self.nodes[n].nmt.wait_for_heartbeat(1.0), "PRE-OPERATIONAL")
        self.nmt_all("OPERATIONAL", 0x05)
        for n in NODES:
            self.assertEqual(self.nodes[n].nmt.wait_for_heartbeat(1.0), "OPERATIONAL")
        self.nmt_all("PRE-OPERATIONAL", 0x7F)

    def test_04_heartbeat_period_follows_0x1017(self):
        def measured(node, seconds):
            t0 = time.monotonic()
            time.sleep(seconds)
            return self.heartbeats.median_period_s(node, t0, time.monotonic())

        self.assertAlmostEqual(measured(1, 1.2), 0.100, delta=0.015)
        self.assertEqual(int.from_bytes(self.nodes[1].sdo.upload(0x1017, 0), "little"), 100)
        self.nodes[1].sdo.download(0x1017, 0, (250).to_bytes(2, "little"))
        try:
            self.assertEqual(int.from_bytes(self.nodes[1].sdo.upload(0x1017, 0), "little"), 250)
            self.assertAlmostEqual(measured(1, 2.0), 0.250, delta=0.03)
            self.assertAlmostEqual(measured(2, 1.0), 0.100, delta=0.015)  # the other nodes keep theirs
        finally:
            self.nodes[1].sdo.download(0x1017, 0, (100).to_bytes(2, "little"))
        self.assertAlmostEqual(measured(1, 1.2), 0.100, delta=0.015)

    def test_05_device_type_is_cia402(self):
        for n in NODES:
            self.assertEqual(self.sdo_u32(n, 0x1000) & 0xFFFF, 0x0192, "node %d" % n)

    def test_06_identity_readable(self):
        od = self.canopen.import_od(self.eds, node_id=1)
        for n in NODES:
            count = self.nodes[n].sdo.upload(0x1018, 0)
            self.assertEqual(len(count), 1)
            self.assertGreaterEqual(count[0], 1)
            self.assertLessEqual(count[0], 4)
            self.assertEqual(self.sdo_u32(n, 0x1018, 1), od[0x1018][1].default, "node %d vendor id" % n)
            for sub in range(2, count[0] + 1):
                self.sdo_u32(n, 0x1018, sub)

    def test_07_import_od_reads_the_eds(self):
        od = self.canopen.import_od(self.eds, node_id=1)
        for index in (0x1000, 0x1001, 0x1017, 0x1018, 0x1400, 0x1600, 0x1800, 0x1A00,
                      0x6040, 0x6041, 0x6060, 0x6061, 0x6064, 0x606C, 0x60FF, 0x6502):
            self.assertIn(index, od, "0x%04X missing from %s" % (index, self.eds))
        self.assertEqual(od[0x1000].default & 0xFFFF, 0x0192)
        self.assertIn(od[0x1000].access_type, ("ro", "const"))
        self.assertEqual(od[0x1017].access_type, "rw")
        self.assertEqual(od[0x1017].default, 100)
        self.assertEqual(od[0x6040].data_type, self.canopen.objectdictionary.UNSIGNED16)
        self.assertEqual(od[0x6041].data_type, self.canopen.objectdictionary.UNSIGNED16)
        self.assertEqual(od[0x60FF].data_type, self.canopen.objectdictionary.INTEGER32)
        self.assertEqual(od[0x6502].default & (1 << 8), 1 << 8, "csv not in 0x6502")
        # The node's dictionary through the EDS: a typed read by name.
        node = self.canopen.RemoteNode(2, od)
        self.use_node(node)
        try:
            self.assertEqual(node.sdo[0x1000].raw & 0xFFFF, 0x0192)
            self.assertEqual(node.sdo[0x1017].raw, 100)
        finally:
            self.use_node(self.nodes[2])  # back to the raw node for the other cases

    def test_08_sdo_abort_codes(self):
        for n in NODES:
            self.assertEqual(self.abort_code(lambda: self.nodes[n].sdo.download(0x1000, 0, b"\0\0\0\0")),
                             0x06010002, "node %d: write to read-only 0x1000" % n)
            self.assertEqual(self.abort_code(lambda: self.nodes[n].sdo.upload(0x5FFF, 0)),
                             0x06020000, "node %d: read of missing 0x5FFF" % n)
        self.assertEqual(self.sdo_u32(1, 0x1000) & 0xFFFF, 0x0192)  # the write changed nothing

    def test_09_cia402_operation_enabled_csv_velocity(self):
        od = self.canopen.import_od(self.eds, node_id=1)
        node = self.canopen.BaseNode402(1, od)
        self.use_node(node)
        try:
            self.nmt_all("PRE-OPERATIONAL", 0x7F)
            node.nmt.state = "PRE-OPERATIONAL"  # canopen's view, for setup_402_state_machine
            node.setup_402_state_machine()      # PDO configuration read by SDO
            self.assertIn(0x6041, node.tpdo_values)
            self.assertIn(0x6040, node.rpdo_pointers)
            self.assertIn(0x60FF, node.rpdo_pointers)
            self.nmt_all("OPERATIONAL", 0x05)
            self.network.sync.start(0.01)
            rpdo = node.rpdo_pointers[0x6040].pdo_parent
            rpdo.start(0.02)  # feeds the drive's 100 ms RPDO watchdog
            # csp first, so that the switch to csv is seen (csv is the drive's default).
            node.op_mode = "CYCLIC SYNCHRONOUS POSITION"
            self.assertEqual(node.sdo[0x6061].raw, CSP_MODE)
            node.op_mode = "CYCLIC SYNCHRONOUS VELOCITY"
            self.assertEqual(node.sdo[0x6061].raw, CSV_MODE)
            self.assertEqual(node.sdo[0x6060].raw, CSV_MODE)
            node.state = "OPERATION ENABLED"
            self.assertEqual(node.state, "OPERATION ENABLED")
            self.assertEqual(node.statusword & 0x6F, 0x27)
            target_mrad_s = 10000  # 10 rad/s at the motor shaft
            node.rpdo_pointers[0x60FF].raw = target_mrad_s
            node.rpdo_pointers[0x60FF].pdo_parent.update()
            deadline = time.monotonic() + 5.0
            # the default TPDO1 carries 0x2004 (0x606C in 0.1 rad/s, 16 bits); 0x606C
            # itself is CiA 402's INTEGER32 in the unit of 0x60FF (mrad/s)
            expected = target_mrad_s / 100.0
            tolerance = 0.02 * expected + 2   # 2 % + 0.2 rad/s
            while time.monotonic() < deadline and abs(node.tpdo_values.get(0x2004, 0) - expected) > tolerance:
                time.sleep(0.05)
            time.sleep(0.5)  # settled, not passing through
            self.assertAlmostEqual(node.tpdo_values[0x2004], expected, delta=tolerance)
            self.assertAlmostEqual(node.sdo[0x606C].raw, target_mrad_s, delta=100 * tolerance)
            self.assertEqual(node.sdo[0x60FF].raw, target_mrad_s)
            self.assertEqual(node.state, "OPERATION ENABLED")
            node.rpdo_pointers[0x60FF].raw = 0
            node.rpdo_pointers[0x60FF].pdo_parent.update()
            time.sleep(0.5)
            node.state = "SWITCH ON DISABLED"
            self.assertEqual(node.state, "SWITCH ON DISABLED")
        finally:
            for pdo_map in node.rpdo.map.values():
                pdo_map.stop()
            self.network.sync.stop()
            self.use_node(self.nodes[1])
            self.network.nmt.state = "PRE-OPERATIONAL"


if __name__ == "__main__":
    rostest.rosrun(PKG, "canopen_conformance", CanopenConformanceTest)

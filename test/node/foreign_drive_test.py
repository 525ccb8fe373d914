#!/usr/bin/python3
"""A drive that is not ours (foreign_drive.test): three CiA 402 drives emulated here with the
PyPI canopen package's LocalNode on the userspace bus, their dictionary from
test/node/emulated_cia402_drive.eds (vendor 0x00000ABC, product 0x00402001, velocities in
rpm, power-on mapping unlike the kiwi amplifier's), the CiA 402 state machine written below.
kiwi_controller_node runs in the cia402 profile with drive_velocity_unit_rad_s = 2*pi/60.
Asserted: commissioning identified the drives (/diagnostics: vendor, product, name, 0x6502)
and mapped them (RPDO1 = 0x6040 + 0x60FF, TPDO1 = 0x6041 + 0x606C, TPDO2 = 0x6064, both every
SYNC, 0x6060 = 9, RPDO3 off); they reach Operation enabled; for a commanded 0.2 m/s forward the
RPDO1 0x60FF values are the node's wheel speeds in rpm (the node's diagnostics say the same
value) and the odometry, computed from the emulated 0x606C/0x6064, follows the twist."""
import math
import os
import struct
import sys
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import amplifier_statuses, wait_for  # noqa: E402

NODES = (1, 2, 3)
COUNTS_PER_REV = 16384  # encoder_counts_per_rev of config/controller.yaml
RPM = 2.0 * math.pi / 60.0

# CiA 402 statusword of each state (bit 4 voltage enabled, bit 9 remote)
SW = {'switch on disabled': 0x0250, 'ready to switch on': 0x0231, 'switched on': 0x0233,
      'operation enabled': 0x0237, 'fault': 0x0218}


def import_pinned_canopen(pydeps):
    if not os.path.isdir(os.path.join(pydeps, 'canopen')):
        raise AssertionError("canopen not installed in ~pydeps '%s': run scripts/setup.sh" % pydeps)
    sys.path.insert(0, pydeps)
    import canopen  # noqa: E402
    return canopen


class EmulatedDrive:
    """One drive: SDO server and NMT/heartbeat by canopen's LocalNode; RPDO decode, the state
    machine, the velocity loop (first order, 20 ms) and the TPDOs on SYNC here, by the mapping
    its dictionary holds."""

    def __init__(self, canopen, network, node_id, eds):
        self.network, self.id = network, node_id
        self.node = canopen.LocalNode(node_id, canopen.import_od(eds, node_id=node_id))
        network.add_node(self.node)
        self.lock = threading.Lock()
        self.state = 'switch on disabled'
        self.target_rpm = 0
        self.velocity_rpm = 0.0
        self.position = 0.0
        self.last_t = None
        self.syncs = {0x1800: 0, 0x1801: 0}  # SYNCs since the TPDO's last transmission
        self.rpdo1 = []  # (controlword, 0x60FF) as received
        network.subscribe(0x200 + node_id, self.on_rpdo1)
        network.subscribe(0x80, self.on_sync)
        self.node.nmt.send_command(0x80)  # boot-up, then Pre-operational

    def raw(self, index, sub=None):
        v = self.node.sdo[index] if sub is None else self.node.sdo[index][sub]
        return v.raw

    def mapping(self, map_index):
        return [self.raw(map_index, k) for k in range(1, self.raw(map_index, 0) + 1)]

    def on_rpdo1(self, can_id, data, timestamp):
        if self.node.nmt.state != 'OPERATIONAL' or self.raw(0x1400, 1) & 0x80000000:
            return
        if self.mapping(0x1600) != [0x60400010, 0x60FF0020] or len(data) != 6:
            return
        controlword, target = struct.unpack('<Hi', bytes(data))
        with self.lock:
            self.rpdo1.append((controlword, target))
            self.target_rpm = target
            self.command(controlword)

    def command(self, cw):
        s = self.state
        if s == 'fault':
            if cw & 0x80:
                self.state = 'switch on disabled'
        elif not cw & 0x02:                      # disable voltage
            self.state = 'switch on disabled'
        elif (cw & 0x87) == 0x06:                # shutdown
            self.state = 'ready to switch on'
        elif (cw & 0x8F) == 0x07 and s in ('ready to switch on', 'operation enabled'):
            self.state = 'switched on'           # switch on / disable operation
        elif (cw & 0x8F) == 0x0F and s in ('switched on', 'ready to switch on', 'operation enabled'):
            self.state = 'operation enabled'

    def on_sync(self, can_id, data, timestamp):
        if self.node.nmt.state != 'OPERATIONAL':
            self.syncs = {0x1800: 0, 0x1801: 0}  # CiA 301: counted from Operational's first SYNC
            return
        now = time.monotonic()
        with self.lock:
            dt = 0.0 if self.last_t is None else min(0.1, now - self.last_t)
            self.last_t = now
            goal = self.target_rpm if self.state == 'operation enabled' else 0.0
            self.velocity_rpm += (goal - self.velocity_rpm) * min(1.0, dt / 0.02)
            self.position += self.velocity_rpm / 60.0 * COUNTS_PER_REV * dt
            values = {0x6041: struct.pack('<H', SW[self.state]),
                      0x606C: struct.pack('<i', int(round(self.velocity_rpm))),
                      0x6064: struct.pack('<i', (int(round(self.position)) + (1 << 31)) % (1 << 32) - (1 << 31))}
        for comm, cob in ((0x1800, 0x180), (0x1801, 0x280)):
            every = self.raw(comm, 2)  # transmission type n: every n-th SYNC
            if self.raw(comm, 1) & 0x80000000 or not 1 <= every <= 240:
                continue
            self.syncs[comm] += 1
            if self.syncs[comm] < every:
                continue
            self.syncs[comm] = 0
            payload = b''
            for entry in self.mapping(comm + 0x200):
                payload += values.get(entry >> 16, b'\0' * ((entry & 0xFF) // 8))
            self.network.send_message(cob + self.id, payload)


class ForeignDrive(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('foreign_drive_test')
        canopen = import_pinned_canopen(rospy.get_param('~pydeps'))
        cls.network = canopen.Network()
        cls.network.connect(interface='kiwi_udp', channel=rospy.get_param('~bus'))
        cls.drives = {n: EmulatedDrive(canopen, cls.network, n, rospy.get_param('~eds')) for n in NODES}

    @classmethod
    def tearDownClass(cls):
        cls.network.disconnect()

    def setUp(self):
        self.odom = None
        self.wheels = {}
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=10)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=10)

    def on_odom(self, m):
        self.odom = m

    def on_diagnostics(self, m):
        for _, node, values in amplifier_statuses(m):
            self.wheels[node] = values

    def test_identify_map_enable_drive(self):
        enabled = lambda: len(self.wheels) == 3 and all(
            w.get('drive state') == 'Operation enabled' for w in self.wheels.values())
        self.assertTrue(wait_for(enabled, 25.0), 'wheel diagnostics: %r' % self.wheels)
        for n, d in self.drives.items():
            w = self.wheels[n]
            self.assertEqual(w.get('vendor id'), '0x00000ABC', n)
            self.assertEqual(w.get('product code'), '0x00402001', n)
            self.assertEqual(w.get('serial number'), '0x0000BEEF', n)
            self.assertEqual(w.get('device name'), 'emu402 drive', n)
            self.assertEqual(w.get('supported drive modes'), '0x00000385', n)
            self.assertEqual(d.mapping(0x1600), [0x60400010, 0x60FF0020], n)
            self.assertEqual(d.mapping(0x1A00), [0x60410010, 0x606C0020], n)
            self.assertEqual(d.mapping(0x1A01), [0x60640020], n)
            self.assertEqual(d.raw(0x1400, 1), 0x200 + n)
            self.assertEqual(d.raw(0x1800, 1), 0x180 + n)
            self.assertEqual(d.raw(0x1801, 1), 0x280 + n)
            self.assertEqual(d.raw(0x1800, 2), 1)
            self.assertEqual(d.raw(0x1801, 2), 10)  # feedback_tpdo2_divider's default
            self.assertEqual(d.raw(0x1402, 1), 0x80000400 + n)  # RPDO3 off
            self.assertEqual(d.raw(0x6060), 9)
            self.assertEqual(d.raw(0x1017), 100)
            self.assertEqual(d.node.nmt.state, 'OPERATIONAL')
        # 0.2 m/s forward
        t = Twist()
        t.linear.x = 0.2
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            self.cmd.publish(t)
            time.sleep(0.02)
        radius_m = rospy.get_param('/kiwi_controller/robot/wheel_radius')
        gear = rospy.get_param('/kiwi_controller/robot/motor/gear_ratio')
        rims = []
        for n, d in self.drives.items():
            with d.lock:
                cw, rpm = d.rpdo1[-1]
            self.assertEqual(cw & 0x8F, 0x0F, n)  # Enable operation
            w = self.wheels[n]
            # the node's own record of the last 0x60FF (diagnostics lag the bus by < 1 s)
            self.assertAlmostEqual(int(w['target velocity sent [drive unit]']), rpm, delta=2)
            rim = float(w['reference [m/s]'])
            rims.append(rim)
            # 0x60FF = rim speed / wheel radius * gear ratio in rpm
            self.assertAlmostEqual(rpm, rim / radius_m * gear / RPM, delta=2.0, msg='node %d' % n)
            # 0x606C (rpm) back to a rim speed by the node
            self.assertAlmostEqual(float(w['measured [m/s]']), rim, delta=0.02)
        # a pure translation on three wheels 120 deg apart: the rim speeds sum to zero
        self.assertAlmostEqual(sum(rims), 0.0, delta=0.01)
        self.assertGreater(max(abs(r) for r in rims), 0.15)  # 0.2 m/s * cos 30 deg = 0.173
        self.assertTrue(wait_for(lambda: self.odom is not None, 2.0))
        self.assertAlmostEqual(self.odom.twist.twist.linear.x, 0.2, delta=0.03)
        self.assertAlmostEqual(self.odom.twist.twist.linear.y, 0.0, delta=0.03)
        self.assertAlmostEqual(self.odom.twist.twist.angular.z, 0.0, delta=0.05)


if __name__ == '__main__':
    rostest.rosrun('kiwi_controller', 'foreign_drive', ForeignDrive)

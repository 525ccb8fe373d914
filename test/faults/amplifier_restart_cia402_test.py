#!/usr/bin/python3
"""An amplifier power-cycles while the simulated robot drives in the cia402 drive profile
(amplifier_restart_cia402.test): the drive boots with its default PDO mapping and heartbeat
period, the node commissions that node again by SDO (identity, 0x1017, the standard mapping),
sends NMT start and enables it. Asserted: wheel 2's diagnostics count one re-commissioning and
no failure, wheels 1 and 3 none; all three Operation enabled again within 10 s; the fault stop
holds without a command (odometry twist below 0.02 m/s after 1 s); a fresh 0.3 m/s command is
followed by the odometry within 0.05 m/s after 1.5 s."""
import os
import sys
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import String
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import amplifier_statuses, wait_for  # noqa: E402

READY_TIMEOUT_S = 20.0
RECOMMISSION_TIMEOUT_S = 10.0
VX_MPS = 0.3
RESTART = 'restart wheel=2 off=0.2'


class AmplifierRestartCia402(unittest.TestCase):
    def setUp(self):
        self.odom = None
        self.wheels = {}
        self.applied = []
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=10)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        rospy.Subscriber('sim/fault_applied', String, lambda m: self.applied.append(m.data), queue_size=10)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=10)
        self.inject = rospy.Publisher('sim/inject_fault', String, queue_size=10, latch=True)

    def on_odom(self, m):
        self.odom = m

    def on_diagnostics(self, m):
        for name, _, values in amplifier_statuses(m):
            self.wheels[name] = values

    def drive(self, seconds):
        t = Twist()
        t.linear.x = VX_MPS
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.cmd.publish(t)
            time.sleep(0.02)

    def enabled(self):
        return len(self.wheels) == 3 and all(w.get('drive state') == 'Operation enabled' for w in self.wheels.values())

    def wheel(self, n):
        # the status name carries the node's name as a prefix
        suffix = 'wheel %d amplifier (node %d)' % (n, n)
        return next((w for name, w in self.wheels.items() if name.endswith(suffix)), {})

    def test_restarted_amplifier_is_commissioned_again(self):
        self.assertTrue(wait_for(self.enabled, READY_TIMEOUT_S), 'wheel diagnostics: %r' % self.wheels)
        for n in (1, 2, 3):
            self.assertEqual(self.wheel(n).get('re-commissioned'), '0', self.wheel(n))
        self.drive(1.0)
        self.assertAlmostEqual(self.odom.twist.twist.linear.x, VX_MPS, delta=0.05)
        self.inject.publish(String(data=RESTART))
        self.assertTrue(wait_for(lambda: RESTART in self.applied, 5.0), 'fault not applied: %r' % self.applied)
        back = lambda: self.wheel(2).get('re-commissioned') == '1' and self.enabled()
        self.assertTrue(wait_for(back, RECOMMISSION_TIMEOUT_S), 'wheel diagnostics: %r' % self.wheels)
        self.assertEqual(self.wheel(2).get('re-commissioning failures'), '0')
        for n in (1, 3):
            self.assertEqual(self.wheel(n).get('re-commissioned'), '0', self.wheel(n))
        # no command since the restart: the fault stop holds
        time.sleep(1.0)
        self.assertLess(abs(self.odom.twist.twist.linear.x), 0.02)
        # a fresh command: all three wheels follow it (wheel 2 only with its mapping rewritten)
        self.drive(1.5)
        self.assertAlmostEqual(self.odom.twist.twist.linear.x, VX_MPS, delta=0.05)
        self.assertAlmostEqual(self.odom.twist.twist.linear.y, 0.0, delta=0.05)
        sent = [abs(int(w['target velocity sent [drive unit]'])) for w in self.wheels.values()]
        self.assertTrue(all(v > 1000 for v in sent), sent)


if __name__ == '__main__':
    rospy.init_node('amplifier_restart_cia402_test')
    rostest.rosrun('kiwi_controller', 'amplifier_restart_cia402', AmplifierRestartCia402)

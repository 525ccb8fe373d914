#!/usr/bin/python3
"""The simulated robot in the cia402 drive profile (cia402_profile.test): the node maps the
firmware amplifiers' standard objects by SDO at start-up (0x6040 + 0x60FF in, 0x6041 + 0x606C
and 0x6064 out) and drives them. Asserted: each wheel's diagnostics show the drive
commissioned (0x6502 = 0x180 read) and Operation enabled; a commanded twist of 0.3 m/s
forward, 0.4 rad/s is followed by the odometry (twist within 0.05 m/s / 0.1 rad/s after 1.5 s)
and the robot moves 0.3 m/s * held time (within 25 %)."""
import math
import os
import sys
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import amplifier_statuses, wait_for  # noqa: E402

READY_TIMEOUT_S = 20.0
VX_MPS, WZ_RAD_S = 0.3, 0.4


class Cia402Profile(unittest.TestCase):
    def setUp(self):
        self.odom = None
        self.wheels = {}
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=10)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=10)

    def on_odom(self, m):
        self.odom = m

    def on_diagnostics(self, m):
        for name, _, values in amplifier_statuses(m):
            self.wheels[name] = values

    def drive(self, seconds):
        t = Twist()
        t.linear.x, t.angular.z = VX_MPS, WZ_RAD_S
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.cmd.publish(t)
            time.sleep(0.02)

    def test_odometry_follows_a_twist(self):
        enabled = lambda: len(self.wheels) == 3 and all(
            w.get('drive state') == 'Operation enabled' for w in self.wheels.values())
        self.assertTrue(wait_for(enabled, READY_TIMEOUT_S), 'wheel diagnostics: %r' % self.wheels)
        for name, w in self.wheels.items():
            self.assertEqual(w.get('supported drive modes'), '0x00000180', name)
        self.assertTrue(wait_for(lambda: self.odom is not None, 5.0), 'no odom')
        x0 = self.odom.pose.pose.position.x
        y0 = self.odom.pose.pose.position.y
        self.drive(1.5)
        tw = self.odom.twist.twist
        self.assertAlmostEqual(tw.linear.x, VX_MPS, delta=0.05)
        self.assertAlmostEqual(tw.linear.y, 0.0, delta=0.05)
        self.assertAlmostEqual(tw.angular.z, WZ_RAD_S, delta=0.1)
        # the RPDO1 targets of a moving robot: non-zero 0x60FF on every wheel
        sent = [abs(int(w['target velocity sent [drive unit]'])) for w in self.wheels.values()]
        self.assertTrue(all(v > 1000 for v in sent), sent)
        self.drive(1.0)
        moved = math.hypot(self.odom.pose.pose.position.x - x0, self.odom.pose.pose.position.y - y0)
        # 2.5 s held, the first ~0.3 s ramping: 0.3 m/s · 2.2 s = 0.66 m, along an arc
        self.assertAlmostEqual(moved, 0.66, delta=0.66 * 0.25)


if __name__ == '__main__':
    rospy.init_node('cia402_profile_test')
    rostest.rosrun('kiwi_controller', 'cia402_profile', Cia402Profile)

#!/usr/bin/python3
"""dynamic_reconfigure of the node's friction (friction_reconfigure.test, docs/node.md).
Asserted:
  - the server starts with the values in use, the robot YAML's: friction_coefficient 0.26,
    friction_safety 0.58, the node's friction_recovery_rate_per_s 0.02 and friction_estimation
    true; `rosrun dynamic_reconfigure dynparam get /kiwi_controller` prints the same;
  - friction_coefficient 0.26 -> 0.15: the client gets 0.15 back, and Limits'
    friction_coefficient_in_use is 0.15 within 5 messages, the acceleration space's reserve
    along +x smaller than at 0.26 (the limiter uses it); -> 0.26 again likewise, the reserve
    back to what it was (without an IMU nothing was learnt: the configured mu is in use);
  - friction_safety 1.5, then friction_coefficient -1: each refused whole, the client gets the
    values in use back (0.26, 0.58), exactly one warning line each on /rosout naming the
    parameter, Limits stays at 0.26;
  - a valid set after the refusals is taken (friction_safety 0.5);
  - without an IMU: diagnostics "friction" WARN "no IMU: encoder-only limits", and the line
    "no IMU on imu/data: encoder-only limits; slip cannot be detected" exactly once."""
import os
import subprocess
import sys
import threading
import unittest

import dynamic_reconfigure.client
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import roslib.packages
import rospy
import rostest
from kiwi_controller.msg import Limits
from rosgraph_msgs.msg import Log
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import friction_status, ray_reserve, wait_for  # noqa: E402

READY_TIMEOUT_S = 20.0
NODE = '/kiwi_controller'
YAML = {'friction_coefficient': 0.26, 'friction_safety': 0.58, 'friction_recovery_rate_per_s': 0.02,
        'friction_estimation': True}
FOLLOW_MESSAGES = 5


class FrictionReconfigure(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.limits = []
        self.last = None
        self.warnings = []
        rospy.Subscriber('kiwi_controller/limits', Limits, self.on_limits, queue_size=100)
        rospy.Subscriber('/rosout', Log, self.on_log, queue_size=100)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        self.friction = None

    def on_limits(self, m):
        with self.lock:
            self.limits.append(m.friction_coefficient_in_use)
            self.last = m

    def on_diagnostics(self, m):
        status = friction_status(m)
        if status is not None:
            self.friction = status[:2]

    def on_log(self, m):
        if m.level == Log.WARN and m.name == NODE:
            with self.lock:
                self.warnings.append(m.msg)

    def assert_in_use(self, mu):
        """Limits' friction_coefficient_in_use is `mu` within FOLLOW_MESSAGES messages."""
        with self.lock:
            start = len(self.limits)
        self.assertTrue(wait_for(lambda: len(self.limits) >= start + FOLLOW_MESSAGES, 5.0), 'no Limits')
        with self.lock:
            seen = self.limits[start:start + FOLLOW_MESSAGES]
        self.assertIn(mu, seen, 'friction_coefficient_in_use %r, expected %g' % (seen, mu))
        self.assertEqual(seen[-1], mu)
        with self.lock:
            return ray_reserve(self.last.acceleration_space, (1, 0, 0))

    def assert_config(self, config, expected):
        for key, value in expected.items():
            self.assertEqual(config[key], value, '%s: %r' % (key, config[key]))

    def refused(self, change, parameter):
        with self.lock:
            before = len(self.warnings)
        config = self.client.update_configuration(change)
        self.assert_config(config, YAML)  # the values in use come back
        self.assertTrue(wait_for(lambda: len(self.warnings) > before, 3.0), 'no warning for %r' % change)
        with self.lock:
            lines = [w for w in self.warnings[before:] if w.startswith('dynamic_reconfigure:')]
        self.assertEqual(len(lines), 1, lines)  # and at the end: no more came
        self.assertTrue(lines[0].startswith('dynamic_reconfigure: %s: ' % parameter), lines[0])
        self.assertIn('refused, the friction settings in use stay (friction_coefficient 0.26, friction_safety 0.58, '
                      'friction_recovery_rate_per_s 0.02, friction_estimation true)', lines[0])
        print('refused: %s' % lines[0])
        self.assert_config(self.client.get_configuration(timeout=5.0), YAML)
        self.assert_in_use(0.26)

    def test_friction_follows_dynamic_reconfigure(self):
        self.assertTrue(wait_for(lambda: len(self.limits) > 0, READY_TIMEOUT_S), 'no Limits')
        self.client = dynamic_reconfigure.client.Client(NODE, timeout=10.0)
        self.assert_config(self.client.get_configuration(timeout=5.0), YAML)
        dry_reserve = self.assert_in_use(0.26)
        # `rosrun dynamic_reconfigure dynparam get`, with this interpreter (the first python3 on
        # PATH need not be the one with ROS's modules).
        dynparam = roslib.packages.find_node('dynamic_reconfigure', 'dynparam')
        self.assertTrue(dynparam, 'dynamic_reconfigure dynparam not found')
        run = subprocess.run([sys.executable, dynparam[0], 'get', NODE], capture_output=True, text=True, timeout=30)
        self.assertEqual(run.returncode, 0, run.stderr)
        out = run.stdout
        for key, value in YAML.items():
            self.assertIn("'%s': %r" % (key, value), out)

        config = self.client.update_configuration({'friction_coefficient': 0.15})
        self.assertEqual(config['friction_coefficient'], 0.15)
        self.assertEqual(config['friction_safety'], 0.58)
        wet_reserve = self.assert_in_use(0.15)
        print('+x reserve: %.6f m/s^2 at mu 0.26, %.6f at 0.15' % (dry_reserve, wet_reserve))
        self.assertLess(wet_reserve, dry_reserve - 1e-3)
        self.assertEqual(rospy.get_param(NODE + '/friction_coefficient'), 0.15)
        config = self.client.update_configuration({'friction_coefficient': 0.26})
        self.assertEqual(config['friction_coefficient'], 0.26)
        self.assertAlmostEqual(self.assert_in_use(0.26), dry_reserve, delta=1e-9)

        self.refused({'friction_safety': 1.5}, 'friction_safety')
        self.refused({'friction_coefficient': -1.0}, 'friction_coefficient')

        config = self.client.update_configuration({'friction_safety': 0.5})
        self.assertEqual(config['friction_safety'], 0.5)
        self.assertEqual(config['friction_coefficient'], 0.26)
        self.assertEqual(rospy.get_param(NODE + '/friction_safety'), 0.5)
        self.assert_in_use(0.26)
        # One line per refusal, none for the valid sets.
        with self.lock:
            lines = [w for w in self.warnings if w.startswith('dynamic_reconfigure:')]
        self.assertEqual(len(lines), 2, lines)

        # No IMU on this robot: said once, and in diagnostics.
        self.assertTrue(wait_for(lambda: self.friction == (DiagnosticStatus.WARN, 'no IMU: encoder-only limits'), 5.0),
                        self.friction)
        absent = 'no IMU on imu/data: encoder-only limits; slip cannot be detected'
        self.assertTrue(wait_for(lambda: absent in self.warnings, 5.0), self.warnings)
        with self.lock:
            self.assertEqual(self.warnings.count(absent), 1)


if __name__ == '__main__':
    rospy.init_node('friction_reconfigure_test')
    rostest.rosrun('kiwi_controller', 'friction_reconfigure', FrictionReconfigure)

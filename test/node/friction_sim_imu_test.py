#!/usr/bin/python3
"""The node with the simulator's IMU (friction_sim_imu.test, docs/node.md "IMU and live
friction"). Asserted:
  - the mount from the simulator's static tf in "friction": "'imu_link' at (0.1, 0.05,
    0.15) m" (config/sim.yaml's mount_xyz);
  - diagnostics "friction" OK "IMU ok: mu in use 0.26 (configured 0.26, estimate 0.26)",
    "IMU" ok, the samples used growing by > 100 per second (200 Hz), none refused by the
    node's checks;
  - driving 0.3 m/s forward for 2 s on the uniform dry floor: no Limits with slip_detected,
    friction_coefficient_in_use 0.26 in every one, "slip detections" 0;
  - sim/inject_fault "imu_nan duration=1.0": "friction" WARN "IMU samples refused
    (angular_velocity.x is nan): encoder-only limits" and the warning line; OK again after it;
  - "imu_silence duration=1.5": WARN "IMU stale: encoder-only limits"; OK again after it."""
import math
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from kiwi_controller.msg import Limits
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Log
from std_msgs.msg import String
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import friction_status, wait_for  # noqa: E402

READY_TIMEOUT_S = 20.0
NODE = '/kiwi_controller'
OK_MESSAGE = 'IMU ok: mu in use 0.26 (configured 0.26, estimate 0.26)'


class FrictionSimImu(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.limits = []  # (slip_detected, friction_coefficient_in_use)
        self.friction = None
        self.friction_count = 0
        self.logs = []
        self.speed = 0.0
        rospy.Subscriber('kiwi_controller/limits', Limits, self.on_limits, queue_size=100)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        rospy.Subscriber('/rosout', Log, self.on_log, queue_size=500)
        rospy.Subscriber('sim/ground_truth', Odometry, self.on_truth, queue_size=10)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=10)
        self.fault = rospy.Publisher('sim/inject_fault', String, queue_size=10)

    def on_limits(self, m):
        with self.lock:
            self.limits.append((m.slip_detected, m.friction_coefficient_in_use))

    def on_diagnostics(self, m):
        status = friction_status(m)
        if status is not None:
            with self.lock:
                self.friction = status
                self.friction_count += 1

    def on_log(self, m):
        if m.name == NODE:
            with self.lock:
                self.logs.append(m.msg)

    def on_truth(self, m):
        self.speed = math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y)

    def wait_friction(self, level, message_start, timeout_s):
        ok = wait_for(lambda: self.friction is not None and self.friction[0] == level and
                      self.friction[1].startswith(message_start), timeout_s)
        self.assertTrue(ok, 'friction %r, expected %d "%s..."' % (self.friction, level, message_start))
        with self.lock:
            return self.friction

    def test_the_simulated_imu_is_used(self):
        self.assertTrue(wait_for(lambda: self.friction is not None and self.fault.get_num_connections() > 0,
                                  READY_TIMEOUT_S), 'no friction diagnostics / sim/inject_fault subscriber')
        _, message, values = self.wait_friction(DiagnosticStatus.OK, OK_MESSAGE, 5.0)
        self.assertEqual(message, OK_MESSAGE)
        self.assertEqual(values['IMU mount'], "'imu_link' at (0.1, 0.05, 0.15) m")
        self.assertEqual(values['IMU'], 'ok')
        used, t0 = int(values['IMU samples used']), time.monotonic()
        wait_for(lambda: time.monotonic() - t0 > 1.0 and self.friction_count > 0, 3.0)
        with self.lock:
            values = self.friction[2]
        rate = (int(values['IMU samples used']) - used) / (time.monotonic() - t0)
        print('IMU samples used: %.0f per second' % rate)
        self.assertGreater(rate, 100.0)
        self.assertEqual(values['IMU samples refused (node checks)'], '0')

        # Driving on the dry floor: no slip seen, nothing lowered.
        with self.lock:
            start = len(self.limits)
        t = Twist()
        t.linear.x = 0.3
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            self.cmd.publish(t)
            time.sleep(0.05)
        self.cmd.publish(Twist())
        self.assertGreater(self.speed, 0.2)
        with self.lock:
            driven = self.limits[start:]
            values = self.friction[2]
        self.assertGreater(len(driven), 50)
        self.assertEqual([s for s, _ in driven if s], [])
        self.assertEqual(set(mu for _, mu in driven), {0.26})
        self.assertEqual(values['slip detections'], '0')

        # The simulator's IMU faults: refused, then stale; back each time.
        self.fault.publish(String(data='imu_nan duration=1.0'))
        _, message, _ = self.wait_friction(DiagnosticStatus.WARN, 'IMU samples refused', 3.0)
        self.assertEqual(message, 'IMU samples refused (angular_velocity.x is nan): encoder-only limits')
        self.assertTrue(wait_for(lambda: 'imu/data: angular_velocity.x is nan: sample ignored' in self.logs, 3.0))
        self.wait_friction(DiagnosticStatus.OK, OK_MESSAGE, 5.0)
        self.fault.publish(String(data='imu_silence duration=1.5'))
        _, message, values = self.wait_friction(DiagnosticStatus.WARN, 'IMU stale', 3.0)
        self.assertEqual(message, 'IMU stale: encoder-only limits')
        self.assertEqual(values['IMU'], 'stale')
        self.wait_friction(DiagnosticStatus.OK, OK_MESSAGE, 5.0)
        with self.lock:
            self.assertEqual([s for s, _ in self.limits if s], [])


if __name__ == '__main__':
    rospy.init_node('friction_sim_imu_test')
    rostest.rosrun('kiwi_controller', 'friction_sim_imu', FrictionSimImu)

#!/usr/bin/python3
"""Bad IMU input end to end (imu_bad_input.test, docs/node.md "IMU"). The test publishes
imu/data at 200 Hz in frame test_imu (mounted 90° yawed, at (0.1, 0, 0.2) m in base_link).
Asserted, phase by phase:
  - good samples (the robot at rest, gravity on the sensor's z): the node logs the mount
    "imu/data: sensor 'test_imu' at (0.1, 0, 0.2) m in base_link"; diagnostics "friction" OK
    "IMU ok: ..." with samples used growing;
  - angular_velocity.z NaN for 1 s: the warning "imu/data: angular_velocity.z is nan: sample
    ignored" 1..2 times (throttled: one a second, of 200 samples); "friction" WARN
    "IMU samples refused (angular_velocity.z is nan): encoder-only limits";
  - frozen stamps (one stamp repeated) for 1 s: "imu/data: header.stamp ... is not after the
    previous message's (...): sample ignored" 1..2 times; WARN naming it;
  - linear_acceleration.x 200 m/s^2 (beyond the default 16 g) for 1 s: "imu/data:
    linear_acceleration.x is 200 m/s^2, at the full scale (imu_accel_range_mps2 156.906): sample
    ignored" 1..2 times; WARN naming it;
  - no samples: WARN "IMU stale: encoder-only limits", "IMU" stale;
  - throughout: Limits.slip_detected false and friction_coefficient_in_use 0.26 (the
    configured mu: nothing was learnt); the node keeps running, it still drives on encoders
    (odom > 0.15 m/s within 5 s for a 0.2 m/s command after the bad input), and the samples refused by
    the node's checks are counted (>= 3 x 150)."""
import math
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TransformStamped, Twist
from kiwi_controller.msg import Limits
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import Imu
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import friction_status, wait_for  # noqa: E402

READY_TIMEOUT_S = 20.0
NODE = '/kiwi_controller'
RATE_HZ = 200.0
BAD_PHASE_S = 1.0
G = 9.80665


class ImuBadInput(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.limits_count = 0
        self.slip_seen = False
        self.mu_in_use = set()
        self.friction = None
        self.friction_count = 0
        self.logs = []  # (level, msg)
        self.speed = 0.0
        self.mode = None  # what the publisher thread sends: None, 'good', 'nan', 'frozen', 'saturated'
        rospy.Subscriber('kiwi_controller/limits', Limits, self.on_limits, queue_size=100)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        rospy.Subscriber('/rosout', Log, self.on_log, queue_size=500)
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=10)
        self.imu = rospy.Publisher('imu/data', Imu, queue_size=50)
        # The sensor's mount: base_link <- test_imu, 90 deg yaw, at (0.1, 0, 0.2) m.
        self.tf = tf2_ros.StaticTransformBroadcaster()
        mount = TransformStamped()
        mount.header.stamp = rospy.Time.now()
        mount.header.frame_id = 'base_link'
        mount.child_frame_id = 'test_imu'
        mount.transform.translation.x, mount.transform.translation.z = 0.1, 0.2
        mount.transform.rotation.z = mount.transform.rotation.w = math.sqrt(0.5)
        self.tf.sendTransform(mount)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=10)
        self.running = True
        self.publisher = threading.Thread(target=self.publish_loop)
        self.publisher.start()

    def tearDown(self):
        self.running = False
        self.publisher.join()

    def on_limits(self, m):
        with self.lock:
            self.limits_count += 1
            self.slip_seen |= m.slip_detected
            self.mu_in_use.add(m.friction_coefficient_in_use)

    def on_diagnostics(self, m):
        status = friction_status(m)
        if status is not None:
            with self.lock:
                self.friction = status
                self.friction_count += 1

    def on_log(self, m):
        if m.name == NODE:
            with self.lock:
                self.logs.append((m.level, m.msg))

    def on_odom(self, m):
        self.speed = math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y)

    def publish_loop(self):
        frozen = None
        period = 1.0 / RATE_HZ
        next_t = time.monotonic()
        while self.running and not rospy.is_shutdown():
            next_t += period
            mode = self.mode
            if mode is not None:
                m = Imu()
                m.header.frame_id = 'test_imu'
                m.header.stamp = rospy.Time.now()
                m.orientation_covariance[0] = -1.0  # no orientation (the node does not use it)
                m.linear_acceleration.z = G
                if mode == 'nan':
                    m.angular_velocity.z = float('nan')
                elif mode == 'frozen':
                    frozen = frozen or m.header.stamp
                    m.header.stamp = frozen
                elif mode == 'saturated':
                    m.linear_acceleration.x = 200.0
                self.imu.publish(m)
            time.sleep(max(0.0, next_t - time.monotonic()))

    def warnings_with(self, text):
        with self.lock:
            return [msg for level, msg in self.logs if level == Log.WARN and text in msg]

    def friction_after(self, count):
        """The first "friction" status published after the `count`-th one."""
        self.assertTrue(wait_for(lambda: self.friction_count > count, 3.0), 'no friction diagnostics')
        with self.lock:
            return self.friction

    def wait_friction(self, level, message_start, timeout_s=3.0):
        ok = wait_for(lambda: self.friction is not None and self.friction[0] == level and
                      self.friction[1].startswith(message_start), timeout_s)
        self.assertTrue(ok, 'friction %r, expected %d "%s..."' % (self.friction, level, message_start))
        with self.lock:
            return self.friction

    def bad_phase(self, mode, warning, summary):
        with self.lock:
            count = self.friction_count
        self.mode = mode
        start = time.monotonic()
        level, message, values = self.wait_friction(DiagnosticStatus.WARN, summary, BAD_PHASE_S + 2.0)
        self.assertTrue(message.endswith('): encoder-only limits'), message)
        self.assertEqual(values['IMU last refusal'], message[len('IMU samples refused ('):-len('): encoder-only limits')])
        wait_for(lambda: time.monotonic() - start >= BAD_PHASE_S and self.friction_count > count, BAD_PHASE_S + 2.0)
        self.mode = None
        lines = self.warnings_with(warning)
        print('%s: %d warning line(s) in %.1f s, e.g. %r' % (mode, len(lines), BAD_PHASE_S, lines[:1]))
        self.assertGreaterEqual(len(lines), 1, self.warnings_with('imu/data'))
        self.assertLessEqual(len(lines), 2, lines)  # one a second, of ~200 bad samples
        for line in lines:
            self.assertTrue(line.startswith('imu/data: ') and line.endswith(': sample ignored'), line)
        return lines

    def test_bad_imu_input_falls_back_to_encoder_only(self):
        self.assertTrue(wait_for(lambda: self.limits_count > 0 and self.imu.get_num_connections() > 0,
                                  READY_TIMEOUT_S), 'no Limits / imu/data subscriber')
        # Good samples: the IMU is used.
        self.mode = 'good'
        self.assertTrue(wait_for(lambda: any("imu/data: sensor 'test_imu' at (0.1, 0, 0.2) m in base_link" in msg
                                             for _, msg in self.logs), 5.0), self.logs[-5:])
        _, message, values = self.wait_friction(DiagnosticStatus.OK, 'IMU ok: mu in use 0.26 (configured 0.26', 5.0)
        used_before = int(values['IMU samples used'])
        _, _, values = self.friction_after(self.friction_count + 1)
        self.assertGreater(int(values['IMU samples used']), used_before)
        self.assertEqual(values['IMU'], 'ok')

        self.bad_phase('nan', 'imu/data: angular_velocity.z is nan: sample ignored',
                       'IMU samples refused (angular_velocity.z is nan)')
        frozen = self.bad_phase('frozen', "is not after the previous message's",
                                'IMU samples refused (header.stamp ')
        self.assertTrue(frozen[0].startswith('imu/data: header.stamp '), frozen[0])
        self.bad_phase('saturated', 'imu/data: linear_acceleration.x is 200 m/s^2, at the full scale '
                       '(imu_accel_range_mps2 156.906): sample ignored',
                       'IMU samples refused (linear_acceleration.x is 200 m/s^2')

        # The topic stops: stale.
        _, message, values = self.wait_friction(DiagnosticStatus.WARN, 'IMU stale: encoder-only limits')
        self.assertEqual(message, 'IMU stale: encoder-only limits')
        self.assertEqual(values['IMU'], 'stale')
        refused = int(values['IMU samples refused (node checks)'])
        print('refused by the node: %d, used: %s' % (refused, values['IMU samples used']))
        self.assertGreaterEqual(refused, 3 * 150)
        self.assertEqual(values['slip detected'], 'no')
        self.assertEqual(values['slip detections'], '0')
        self.assertTrue(self.warnings_with('imu/data: stale'), 'no stale line')

        # Still running, on encoder-only limits: it drives.
        count = self.limits_count
        end = time.monotonic() + 5.0
        t = Twist()
        t.linear.x = 0.2
        while time.monotonic() < end and self.speed <= 0.15:
            self.cmd.publish(t)
            time.sleep(0.05)
        self.assertGreater(self.speed, 0.15)
        self.assertGreater(self.limits_count, count)
        with self.lock:
            self.assertFalse(self.slip_seen)
            self.assertEqual(self.mu_in_use, {0.26})


if __name__ == '__main__':
    rospy.init_node('imu_bad_input_test')
    rostest.rosrun('kiwi_controller', 'imu_bad_input', ImuBadInput)

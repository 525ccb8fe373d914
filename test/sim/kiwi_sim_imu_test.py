#!/usr/bin/python3
"""kiwi_sim's IMU (test/sim/kiwi_sim_imu.test, test/sim/sim_imu_test.yaml). The robot stands.

  01 rate, frame,   imu/data: 2 s of simulated time (after the first message seen) hold
     covariances,   400 +- 10 messages (200 +- 5 Hz), stamps 5 ms apart, frame_id imu_link;
     at rest        orientation_covariance[0] = -1, angular velocity / linear acceleration
                    covariances diagonal (density * sqrt(200))^2 of the ICM-42688-P defaults;
                    every message |a_z - 9.81| < 0.1, |a_x|, |a_y| < 0.1, |w| < 0.02 rad/s
  02 static tf      /tf_static base_link -> imu_link = the mount (0.1, 0.05, 0.15), yaw 0.5
  03 faults         imu_nan: NaN in every axis, then finite again; imu_freeze: the same stamp
                    repeated; imu_silence: a gap of >= the duration between two stamps
  04 regions        sim/friction_regions: a closed outline in odom and a "mu M" label per region
"""
import math
import os
import sys
import threading
import unittest

import rospy
import rostest
from sensor_msgs.msg import Imu
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import wait_for  # noqa: E402

PKG = "kiwi_controller"
G = 9.81
GYRO_DENSITY = 2.8e-3 * math.pi / 180.0
ACCEL_DENSITY = 70e-6 * 9.80665


class KiwiSimImu(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("kiwi_sim_imu_test")
        cls.lock = threading.Lock()
        cls.imu = []
        cls.static = []
        cls.applied = []
        rospy.Subscriber("imu/data", Imu, cls.on_imu, queue_size=5000)
        rospy.Subscriber("/tf_static", TFMessage, cls.on_static, queue_size=10)
        rospy.Subscriber("sim/fault_applied", String, cls.on_applied, queue_size=10)
        cls.regions = None
        rospy.Subscriber("sim/friction_regions", MarkerArray, cls.on_regions, queue_size=1)
        cls.fault_pub = rospy.Publisher("sim/inject_fault", String, queue_size=10)

    @classmethod
    def on_imu(cls, msg):
        with cls.lock:
            cls.imu.append(msg)

    @classmethod
    def on_static(cls, msg):
        with cls.lock:
            cls.static.extend(msg.transforms)

    @classmethod
    def on_regions(cls, msg):
        with cls.lock:
            cls.regions = msg

    @classmethod
    def on_applied(cls, msg):
        with cls.lock:
            cls.applied.append(msg.data)

    def messages(self):
        with self.lock:
            return list(self.imu)

    def latest_stamp(self):
        with self.lock:
            return self.imu[-1].header.stamp.to_sec() if self.imu else -1.0

    def test_01_rate_frame_covariance_and_rest(self):
        self.assertTrue(wait_for(lambda: self.messages(), 30.0), "no imu/data")
        # From the first message the subscription saw (the ones before it connected are lost).
        t0 = self.messages()[0].header.stamp.to_sec() + 0.1
        self.assertTrue(wait_for(lambda: self.latest_stamp() > t0 + 2.1, 30.0), "no imu/data 2 s after the first")
        msgs = [m for m in self.messages() if t0 < m.header.stamp.to_sec() <= t0 + 2.0]
        rospy.loginfo("imu/data: %d messages in 2 s of simulated time", len(msgs))
        self.assertTrue(390 <= len(msgs) <= 410, "%d messages in 2 s" % len(msgs))
        for a, b in zip(msgs, msgs[1:]):
            self.assertAlmostEqual(b.header.stamp.to_sec() - a.header.stamp.to_sec(), 0.005, delta=1e-6)
        gyro_var = (GYRO_DENSITY * math.sqrt(200.0)) ** 2
        accel_var = (ACCEL_DENSITY * math.sqrt(200.0)) ** 2
        for m in msgs:
            self.assertEqual(m.header.frame_id, "imu_link")
            self.assertEqual(m.orientation_covariance[0], -1.0)
            for k in range(9):
                diagonal = k in (0, 4, 8)
                self.assertAlmostEqual(m.angular_velocity_covariance[k], gyro_var if diagonal else 0.0,
                                       delta=1e-6 * gyro_var)
                self.assertAlmostEqual(m.linear_acceleration_covariance[k], accel_var if diagonal else 0.0,
                                       delta=1e-6 * accel_var)
            a, w = m.linear_acceleration, m.angular_velocity
            self.assertLess(abs(a.z - G), 0.1)
            self.assertLess(abs(a.x), 0.1)
            self.assertLess(abs(a.y), 0.1)
            self.assertLess(max(abs(w.x), abs(w.y), abs(w.z)), 0.02)  # bias <= 0.5 deg/s + noise

    def test_02_static_tf_is_the_mount(self):
        self.assertTrue(wait_for(lambda: any(t.child_frame_id == "imu_link" for t in self.static), 20.0),
                        "no base_link -> imu_link on /tf_static")
        with self.lock:
            t = [t for t in self.static if t.child_frame_id == "imu_link"][0]
        self.assertEqual(t.header.frame_id, "base_link")
        tr, q = t.transform.translation, t.transform.rotation
        self.assertAlmostEqual(tr.x, 0.1, delta=1e-12)
        self.assertAlmostEqual(tr.y, 0.05, delta=1e-12)
        self.assertAlmostEqual(tr.z, 0.15, delta=1e-12)
        self.assertAlmostEqual(q.x, 0.0, delta=1e-12)
        self.assertAlmostEqual(q.y, 0.0, delta=1e-12)
        self.assertAlmostEqual(q.z, math.sin(0.25), delta=1e-12)
        self.assertAlmostEqual(q.w, math.cos(0.25), delta=1e-12)

    def test_04_friction_regions_for_rviz(self):
        self.assertTrue(wait_for(lambda: self.regions is not None, 20.0), "no sim/friction_regions")
        with self.lock:
            markers = self.regions.markers
        self.assertEqual(len(markers), 4)  # outline + label per region
        outlines = [m for m in markers if m.type == Marker.LINE_STRIP]
        labels = [m.text for m in markers if m.type == Marker.TEXT_VIEW_FACING]
        self.assertEqual([m.header.frame_id for m in outlines], ["odom", "odom"])
        self.assertEqual([len(m.points) for m in outlines], [5, 4])  # closed: the first point again
        self.assertEqual((outlines[0].points[0].x, outlines[0].points[0].y), (-1.0, -1.0))
        self.assertEqual((outlines[0].points[4].x, outlines[0].points[4].y), (-1.0, -1.0))
        self.assertEqual((outlines[1].points[1].x, outlines[1].points[1].y), (2.0, 0.0))
        self.assertEqual(labels, ["mu 0.12", "mu 0.4"])

    def inject(self, text):
        self.assertTrue(wait_for(lambda: self.fault_pub.get_num_connections() > 0, 10.0))
        start = self.latest_stamp()
        self.fault_pub.publish(String(data=text))
        self.assertTrue(wait_for(lambda: text in self.applied, 10.0), "%s not applied" % text)
        return start

    def test_03_faults_change_the_output(self):
        self.assertTrue(wait_for(lambda: self.latest_stamp() > 1.0, 30.0))
        # imu_nan: NaN in every axis, stamps still advancing; finite again afterwards.
        start = self.inject("imu_nan duration=0.2")
        self.assertTrue(wait_for(lambda: self.latest_stamp() > start + 0.5, 10.0))
        window = [m for m in self.messages() if m.header.stamp.to_sec() > start]
        nan = [m for m in window if math.isnan(m.angular_velocity.z)]
        rospy.loginfo("imu_nan: %d NaN messages", len(nan))
        self.assertTrue(35 <= len(nan) <= 42, "%d NaN messages (0.2 s at 200 Hz)" % len(nan))
        for m in nan:
            for v in (m.angular_velocity.x, m.angular_velocity.y, m.linear_acceleration.x,
                      m.linear_acceleration.y, m.linear_acceleration.z):
                self.assertTrue(math.isnan(v))
        self.assertFalse(math.isnan(window[-1].linear_acceleration.z))

        # imu_freeze: the same header stamp (and values) repeated at the rate.
        start = self.inject("imu_freeze duration=0.2")
        self.assertTrue(wait_for(lambda: self.latest_stamp() > start + 0.5, 10.0))
        with self.lock:
            after = self.imu[[m.header.stamp.to_sec() for m in self.imu].index(start):]
        stamps = [m.header.stamp.to_sec() for m in after]
        repeats = max(stamps.count(s) for s in set(stamps))
        rospy.loginfo("imu_freeze: one stamp repeated %d times", repeats)
        self.assertTrue(36 <= repeats <= 43, "stamp repeated %d times" % repeats)

        # imu_silence: nothing for 0.3 s.
        start = self.inject("imu_silence duration=0.3")
        self.assertTrue(wait_for(lambda: self.latest_stamp() > start + 0.6, 10.0))
        stamps = sorted(set(m.header.stamp.to_sec() for m in self.messages() if m.header.stamp.to_sec() >= start))
        gap = max(b - a for a, b in zip(stamps, stamps[1:]))
        rospy.loginfo("imu_silence: longest gap %.3f s", gap)
        self.assertGreaterEqual(gap, 0.3)
        self.assertLess(gap, 0.33)


if __name__ == "__main__":
    rostest.rosrun(PKG, "kiwi_sim_imu", KiwiSimImu)

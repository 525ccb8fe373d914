#!/usr/bin/python3
"""kiwi_sim's simulated arm and payloads (test/sim/kiwi_sim_arm.test).

  01 joint_states  only shoulder_yaw_joint and elbow_joint; every message's positions are the
                   trajectory at the start of the physics step it ends (stamp - 1 ms), 1e-9;
                   messages seen before, inside and after the ramp
  02 wheel loads   standing with the arm held at (1, -1): sim/wheel_slip's load_N are the
                   static loads of config/ethon_arm.urdf's whole body computed here by hand
                   (45 kg, barycentric in the contact triangle), 1e-6 N
  03 payload       20 kg at (0.1, 0, 0.8) on base_link via sim/payload: the loads become the
                   65 kg body's, then mass 0 removes it and they return (1e-6 N)
"""
import math
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import InertiaStamped
from kiwi_controller.msg import WheelSlip
from sensor_msgs.msg import JointState

PKG = "kiwi_controller"
G = 9.81
STEP_S = 1e-3  # sim.physics_rate_hz = 1000 (config/sim.yaml)


def trajectory(t):
    s = min(max(t / 2.0, 0.0), 1.0)
    return 1.0 * s, -1.0 * s


def arm_body(shoulder, elbow):
    """config/ethon_arm.urdf's whole body: mass and CoG (x, y, z) in base_link."""
    c, s = math.cos(shoulder), math.sin(shoulder)
    shoulder_at = (0.1, 0.0, 0.6)
    upper = [shoulder_at[0] + 0.15 * c, shoulder_at[1] + 0.15 * s, 0.6]
    elbow_at = [shoulder_at[0] + 0.3 * c, shoulder_at[1] + 0.3 * s, 0.6]
    # The forearm's x axis: R_z(shoulder) R_y(elbow) x = (c cos e, s cos e, -sin e).
    d = (c * math.cos(elbow), s * math.cos(elbow), -math.sin(elbow))
    fore = [elbow_at[k] + 0.15 * d[k] for k in range(3)]
    parts = [(37.0, (-0.02, 0.02, 0.35)), (4.0, upper), (4.0, fore)]
    return parts


def combine(parts):
    m = sum(p[0] for p in parts)
    return m, [sum(p[0] * p[1][k] for p in parts) / m for k in range(3)]


def static_loads(m, cog):
    """Wheels at 90, 210, 330 deg on r = 0.3: m g times the CoG's barycentric coordinates."""
    n1 = m * G * (cog[1] + 0.15) / 0.45
    diff = m * G * cog[0] / (0.3 * math.cos(math.pi / 6))
    return [n1, 0.5 * (m * G - n1 - diff), 0.5 * (m * G - n1 + diff)]


class KiwiSimArm(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("kiwi_sim_arm_test")
        cls.lock = threading.Lock()
        cls.joints = []
        cls.slip = None
        rospy.Subscriber("joint_states", JointState, cls.on_joints, queue_size=1000)
        rospy.Subscriber("sim/wheel_slip", WheelSlip, cls.on_slip, queue_size=10)
        cls.payload_pub = rospy.Publisher("sim/payload", InertiaStamped, queue_size=10, latch=False)

    @classmethod
    def on_joints(cls, msg):
        with cls.lock:
            cls.joints.append(msg)

    @classmethod
    def on_slip(cls, msg):
        with cls.lock:
            cls.slip = msg

    def wait_for(self, condition, wall_timeout_s):
        deadline = time.monotonic() + wall_timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                if condition():
                    return True
            time.sleep(0.01)
        with self.lock:
            return condition()

    def sim_time(self):
        with self.lock:
            return self.slip.header.stamp.to_sec() if self.slip else -1.0

    def wait_loads(self, expected, wall_timeout_s):
        def close():
            return self.slip is not None and all(abs(self.slip.load_N[i] - expected[i]) < 1e-6 for i in range(3))
        ok = self.wait_for(close, wall_timeout_s)
        with self.lock:
            got = list(self.slip.load_N) if self.slip else None
        self.assertTrue(ok, "loads %s, expected %s" % (got, expected))

    def test_01_joint_states_follow_the_trajectory(self):
        self.assertTrue(self.wait_for(lambda: any(m.header.stamp.to_sec() > 2.5 for m in self.joints), 20.0),
                        "no joint_states past t = 2.5 s")
        with self.lock:
            messages = list(self.joints)
        inside = 0
        for m in messages:
            self.assertEqual(list(m.name), ["shoulder_yaw_joint", "elbow_joint"])
            t = m.header.stamp.to_sec()
            shoulder, elbow = trajectory(t - STEP_S)
            self.assertAlmostEqual(m.position[0], shoulder, delta=1e-9, msg="t = %.3f" % t)
            self.assertAlmostEqual(m.position[1], elbow, delta=1e-9, msg="t = %.3f" % t)
            if 0.2 < t < 1.8:
                inside += 1
        self.assertGreater(inside, 50)  # 100 Hz over the ramp
        self.assertAlmostEqual(messages[-1].position[0], 1.0, delta=1e-12)
        self.assertAlmostEqual(messages[-1].position[1], -1.0, delta=1e-12)

    def test_02_wheel_loads_follow_the_arm_and_the_payload(self):
        self.assertTrue(self.wait_for(lambda: self.slip is not None and self.slip.header.stamp.to_sec() > 2.1, 20.0))
        arm = arm_body(1.0, -1.0)
        m, cog = combine(arm)
        self.assertAlmostEqual(m, 45.0)
        alone = static_loads(m, cog)
        self.wait_loads(alone, 5.0)
        with self.lock:
            self.assertFalse(self.slip.tipped_over)

        payload = InertiaStamped()
        payload.header.frame_id = "base_link"
        payload.inertia.m = 20.0
        payload.inertia.com.x, payload.inertia.com.y, payload.inertia.com.z = 0.1, 0.0, 0.8
        payload.inertia.izz = 0.1  # about its own CoM: no effect on the loads
        payload.inertia.ixx = payload.inertia.iyy = 0.05
        m2, cog2 = combine(arm + [(20.0, (0.1, 0.0, 0.8))])
        carrying = static_loads(m2, cog2)
        self.assertAlmostEqual(sum(carrying), 65.0 * G, delta=1e-9)
        self.assertGreater(abs(carrying[0] - alone[0]), 10.0)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and self.payload_pub.get_num_connections() == 0:
            time.sleep(0.01)
        self.payload_pub.publish(payload)
        self.wait_loads(carrying, 5.0)

        payload.inertia.m = 0.0  # removes it
        payload.inertia.izz = payload.inertia.ixx = payload.inertia.iyy = 0.0
        self.payload_pub.publish(payload)
        self.wait_loads(alone, 5.0)


if __name__ == "__main__":
    rostest.rosrun(PKG, "kiwi_sim_arm", KiwiSimArm)

#!/usr/bin/python3
"""Live mass properties on the simulated robot (live_mass.test): payloads on
kiwi_controller/payload change the node's model, and kiwi_controller/limits reports it.
Asserted (hand-computed; the reserves are test_live_model.cpp's core numbers):
  - at start: mass 37, CoG (-0.02, 0.02, 0.35), I_z 20 (ethon.urdf); the acceleration
    space's reserve of a unit rate along +x 0.8112553548;
  - 20 kg at (0, 0, 0.8) in base_link: mass 57, CoG (-0.74, 0.74, 28.95) / 57,
    I_z 20 + (37 * 20 / 57) * 0.0008; the +x reserve 0.6182026331 (x 0.7620321141),
    +y 0.8123157882 -> 0.7115077094;
  - a NaN mass and an unknown frame: a warning naming the field, the model unchanged (57);
  - mass 0: back to 37 exactly;
  - while driving at 0.3 m/s, 200 kg at (1.0, 0, 0.2): the CoG (0.8408, 0.0031) leaves the
    support polygon -> diagnostics "mass properties" ERROR naming it, the robot stops
    (ground truth < 0.02 m/s within 1.0 s: 0.3 m/s at the x reserve 0.811 m/s^2 is 0.37 s, plus
    the amplifiers' lag) and stays stopped under cmd_vel; mass 0 -> it drives again."""
import math
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import InertiaStamped, Twist
from kiwi_controller.msg import Limits
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import JointState
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import ray_reserve, wait_for  # noqa: E402

READY_TIMEOUT_S = 20.0
ETHON_MASS, ETHON_COG, ETHON_IZ = 37.0, (-0.02, 0.02, 0.35), 20.0
LOADED_MASS = 57.0
LOADED_COG = (-0.74 / 57.0, 0.74 / 57.0, 28.95 / 57.0)
LOADED_IZ = 20.0 + 740.0 / 57.0 * 0.0008
RESERVE_X_ALONE, RESERVE_X_LOADED, RESERVE_X_RATIO = 0.8112553548, 0.6182026331, 0.7620321141
RESERVE_Y_ALONE, RESERVE_Y_LOADED = 0.8123157882, 0.7115077094
STOP_BOUND_S = 1.0


class LiveMass(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.limits = None
        self.limits_count = 0
        self.speed = None
        self.mass_status = None
        self.warnings = []
        self.command = None  # (vx) while a drive thread publishes
        rospy.Subscriber('kiwi_controller/limits', Limits, self.on_limits, queue_size=100)
        rospy.Subscriber('sim/ground_truth', Odometry, self.on_truth, queue_size=100)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        rospy.Subscriber('/rosout', Log, self.on_log, queue_size=100)
        self.payload = rospy.Publisher('kiwi_controller/payload', InertiaStamped, queue_size=10)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=10)
        self.running = True
        self.driver = threading.Thread(target=self.drive_loop)
        self.driver.start()

    def tearDown(self):
        self.running = False
        self.driver.join()

    def on_limits(self, m):
        with self.lock:
            self.limits = m
            self.limits_count += 1

    def on_truth(self, m):
        self.speed = math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y)

    def on_diagnostics(self, m):
        for s in m.status:
            if s.name.endswith('mass properties'):
                self.mass_status = s

    def on_log(self, m):
        if m.level == Log.WARN and m.name.endswith('kiwi_controller'):
            with self.lock:
                self.warnings.append(m.msg)

    def drive_loop(self):
        while self.running and not rospy.is_shutdown():
            if self.command is not None:
                t = Twist()
                t.linear.x = self.command
                self.cmd.publish(t)
            time.sleep(0.05)

    def send(self, m, com, frame='base_link'):
        p = InertiaStamped()
        p.header.frame_id = frame
        p.inertia.m = m
        p.inertia.com.x, p.inertia.com.y, p.inertia.com.z = com
        self.payload.publish(p)

    def latest_after(self, count):
        """A Limits message received after the `count`-th."""
        self.assertTrue(wait_for(lambda: self.limits_count > count + 2, 2.0), 'no Limits')
        with self.lock:
            return self.limits

    def wait_mass(self, mass, timeout_s=2.0):
        ok = wait_for(lambda: self.limits is not None and abs(self.limits.mass - mass) < 1e-6, timeout_s)
        self.assertTrue(ok, 'Limits mass %r, expected %g' % (self.limits and self.limits.mass, mass))
        return self.latest_after(self.limits_count)

    def assert_model(self, m, mass, cog, iz, exact=False):
        if exact:
            self.assertEqual(m.mass, mass)
            self.assertEqual((m.cog.x, m.cog.y, m.cog.z), cog)
            self.assertEqual(m.inertia_z, iz)
        else:
            self.assertAlmostEqual(m.mass, mass, delta=1e-9)
            for got, want in zip((m.cog.x, m.cog.y, m.cog.z), cog):
                self.assertAlmostEqual(got, want, delta=1e-9)
            self.assertAlmostEqual(m.inertia_z, iz, delta=1e-9)

    def test_payloads_change_the_model(self):
        mode = rospy.get_param('~mode', 'payload')
        if mode == 'off':
            return self.stale_model()
        if mode == 'arm':
            return self.arm_joints()
        self.assertTrue(wait_for(lambda: self.limits is not None and self.payload.get_num_connections() > 0,
                                  READY_TIMEOUT_S), 'no Limits / payload subscriber')
        start = self.latest_after(self.limits_count)
        self.assert_model(start, ETHON_MASS, ETHON_COG, ETHON_IZ, exact=False)
        self.assertAlmostEqual(ray_reserve(start.acceleration_space, (1, 0, 0)), RESERVE_X_ALONE, delta=1e-6)
        self.assertAlmostEqual(ray_reserve(start.acceleration_space, (0, 1, 0)), RESERVE_Y_ALONE, delta=1e-6)

        self.send(20.0, (0.0, 0.0, 0.8))
        loaded = self.wait_mass(LOADED_MASS)
        self.assert_model(loaded, LOADED_MASS, LOADED_COG, LOADED_IZ)
        rx = ray_reserve(loaded.acceleration_space, (1, 0, 0))
        self.assertAlmostEqual(rx, RESERVE_X_LOADED, delta=1e-6)
        self.assertAlmostEqual(rx / RESERVE_X_ALONE, RESERVE_X_RATIO, delta=1e-6)
        self.assertAlmostEqual(ray_reserve(loaded.acceleration_space, (0, 1, 0)), RESERVE_Y_LOADED, delta=1e-6)

        # Bad input: a warning naming the field, the model holds.
        self.send(float('nan'), (0.0, 0.0, 0.8))
        self.assertTrue(wait_for(lambda: any('inertia.m' in w for w in self.warnings), 3.0), self.warnings)
        self.send(5.0, (0.0, 0.0, 0.0), frame='no_such_frame')
        self.assertTrue(wait_for(lambda: any("header.frame_id: 'no_such_frame'" in w for w in self.warnings), 3.0),
                        self.warnings)
        self.assert_model(self.latest_after(self.limits_count), LOADED_MASS, LOADED_COG, LOADED_IZ)
        nan_line = [w for w in self.warnings if 'inertia.m' in w][0]
        self.assertIn('must be a finite number >= 0 (got nan)', nan_line)

        self.send(0.0, (0.0, 0.0, 0.0))
        back = self.wait_mass(ETHON_MASS)
        self.assertEqual(back.mass, start.mass)
        self.assertEqual((back.cog.x, back.cog.y, back.cog.z), (start.cog.x, start.cog.y, start.cog.z))
        self.assertEqual(back.inertia_z, start.inertia_z)

        # Driving; then the CoG leaves the support polygon.
        self.command = 0.3
        self.assertTrue(wait_for(lambda: self.speed is not None and self.speed > 0.25, 10.0), 'speed %r' % self.speed)
        self.assertEqual(self.mass_status.level, DiagnosticStatus.OK, self.mass_status.message)
        sent = time.monotonic()
        self.send(200.0, (1.0, 0.0, 0.2))
        self.assertTrue(wait_for(lambda: self.speed < 0.02, STOP_BOUND_S + 1.0), 'speed %r' % self.speed)
        stopped_after = time.monotonic() - sent
        print('stopped %.3f s after the 200 kg payload' % stopped_after)
        self.assertLess(stopped_after, STOP_BOUND_S)
        self.assertTrue(wait_for(lambda: self.mass_status.level == DiagnosticStatus.ERROR, 2.0),
                        self.mass_status.message)
        self.assertIn('outside the support polygon', self.mass_status.message)
        self.assertIn('CoG (0.8408, 0.003122) m', self.mass_status.message)
        # The model in use is the last good one (37 kg), and the robot stays put under cmd_vel.
        self.assertEqual(self.latest_after(self.limits_count).mass, ETHON_MASS)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            self.assertLess(self.speed, 0.02)
            time.sleep(0.02)

        self.send(0.0, (0.0, 0.0, 0.0))
        self.assertTrue(wait_for(lambda: self.speed > 0.1, 5.0), 'speed %r' % self.speed)
        self.assertTrue(wait_for(lambda: self.mass_status.level == DiagnosticStatus.OK, 2.0),
                        self.mass_status.message)

    def stale_model(self):
        """live_mass_properties false: the start-up model throughout, whatever is loaded."""
        self.assertTrue(wait_for(lambda: self.limits is not None and self.mass_status is not None, READY_TIMEOUT_S),
                        'no Limits / diagnostics')
        self.assertEqual(self.payload.get_num_connections(), 0)  # the node does not listen
        self.assertEqual(self.mass_status.level, DiagnosticStatus.OK)
        self.assertEqual(self.mass_status.message, 'live mass properties off: the start-up model')
        self.send(20.0, (0.0, 0.0, 0.8))
        time.sleep(0.5)
        stale = self.latest_after(self.limits_count)
        self.assert_model(stale, ETHON_MASS, ETHON_COG, ETHON_IZ)
        self.assertAlmostEqual(ray_reserve(stale.acceleration_space, (1, 0, 0)), RESERVE_X_ALONE, delta=1e-6)
        # The 200 kg that tips the robot: a stale model keeps driving.
        self.command = 0.3
        self.assertTrue(wait_for(lambda: self.speed is not None and self.speed > 0.25, 10.0), 'speed %r' % self.speed)
        self.send(200.0, (1.0, 0.0, 0.2))
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            self.assertGreater(self.speed, 0.25)
            time.sleep(0.02)
        self.assertEqual(self.latest_after(self.limits_count).mass, ETHON_MASS)
        self.assertEqual(self.mass_status.level, DiagnosticStatus.OK)

    def arm_joints(self):
        """config/ethon_arm.urdf: the arm's joint_states move the CoG; foreign names ignored,
        NaN refused. q = 0: 45 kg, CoG (2.46, 0.74, 17.75) / 45 (the arm along +x at 0.6 m);
        shoulder yaw 90 deg: CoG (0.06, 3.14, 17.75) / 45. I_z = sum(own izz + m |r_xy|^2) - M |c_xy|^2:
        q = 0: 21.5529333 - 6.5992 / 45 = 21.40628444; yawed: 20 + 0.0633333 + 37 * 0.0008
        + 4 * 0.0325 + 4 * 0.2125 - 9.8632 / 45 = 20.85375111 (the shoulder axis is 0.1 m forward)."""
        joints = rospy.Publisher('joint_states', JointState, queue_size=10)
        self.assertTrue(wait_for(lambda: self.limits is not None and joints.get_num_connections() >= 2,
                                  READY_TIMEOUT_S), 'no Limits / joint_states subscribers')
        start = self.latest_after(self.limits_count)
        self.assert_model(start, 45.0, (2.46 / 45.0, 0.74 / 45.0, 17.75 / 45.0), start.inertia_z)
        self.assertAlmostEqual(start.inertia_z, 21.40628444, delta=1e-8)

        def publish(names, positions):
            m = JointState()
            m.header.stamp = rospy.Time.now()
            m.name, m.position = names, positions
            joints.publish(m)

        publish(['camera_pan', 'shoulder_yaw_joint', 'elbow_joint'], [0.3, math.pi / 2, 0.0])
        self.assertTrue(wait_for(lambda: abs(self.limits.cog.y - 3.14 / 45.0) < 1e-9, 2.0), self.limits.cog)
        turned = self.latest_after(self.limits_count)
        yawed_iz = 20.0 + 0.0321333333333333 + 0.0312 + 37 * 0.0008 + 4 * 0.0325 + 4 * 0.2125 - 9.8632 / 45.0
        self.assertAlmostEqual(yawed_iz, 20.85375111, delta=1e-8)
        self.assert_model(turned, 45.0, (0.06 / 45.0, 3.14 / 45.0, 17.75 / 45.0), yawed_iz)
        publish(['shoulder_yaw_joint', 'elbow_joint'], [0.0, float('nan')])
        self.assertTrue(wait_for(lambda: any('joint elbow_joint position: must be finite (got nan)' in w
                                              for w in self.warnings), 3.0), self.warnings)
        self.assert_model(self.latest_after(self.limits_count), 45.0, (0.06 / 45.0, 3.14 / 45.0, 17.75 / 45.0),
                          yawed_iz)


if __name__ == '__main__':
    rospy.init_node('live_mass_test')
    rostest.rosrun('kiwi_controller', 'live_mass', LiveMass)

#!/usr/bin/python3
"""The full stack across a wet patch (slip_patch.test, slip_patch_off.test):
launch/simulated_robot.launch (kiwi_sim with its IMU on imu/data, kiwi_controller_node,
robot_state_publisher) with one sim.friction_regions entry, x 1.5..3.0 m, y -2..2 m, mu 0.12
(the robot's mu 0.26, friction_safety 0.58), wall-clock time.

The route (the lockstep measurement's, sim::patchRoute in src/sim/slip_route.cpp): cmd_vel at
50 Hz, 0.8 m/s along x for 2.6 s (onto the patch), (0.5, 0.5) m/s at 0.6 rad/s for 1.2 s (the
turn, on the patch), 0.8 m/s along x for 2.5 s (off it), then zero; the robot rests on the dry
floor while the friction estimate recovers.

Measured (printed as "SLIP PATCH: ..."): slip time (the sum of sim/wheel_slip sample periods with a
wheel slipping), the distance driven slipping (sim/ground_truth), the detection delay (the first
Limits with slip_detected after the first slipping sample), the lowest friction_coefficient_in_use,
tip-overs, the odometry error at rest against sim/ground_truth, the time from the patch exit (the
ground truth past x = 3.0 + the base radius) until mu in use is back to 95 % of the configured.

~expect on (friction_estimation true): slip time <= ~slip_bound_s, detected, no tip-over, mu in use
lowered below the configured and back within 95 % after ~recovery_bound_s from the exit.
~expect off (friction_estimation false): mu in use stays the configured, and the route slips
longer than ~slip_bound_s (what the estimate buys).
~csv (optional): the Limits samples and the slip per wheel, for scripts/slip_plot.py.
~min_friction_at_most (optional, with on): the lowest mu in use is at most this.
"""
import math
import os
import sys
import threading
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from kiwi_controller.msg import Limits, TipOver, WheelSlip, WheelStates
from nav_msgs.msg import Odometry
from visualization_msgs.msg import Marker, MarkerArray
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import wait_for  # noqa: E402

READY_TIMEOUT_S = 25.0
ROUTE = [((0.8, 0.0, 0.0), 2.6), ((0.5, 0.5, 0.6), 1.2), ((0.8, 0.0, 0.0), 2.5)]
PATCH_END_X = 3.0
BASE_RADIUS_M = 0.25  # beyond it every wheel is off the patch (Ethon's contacts at 0.2 m)


class SlipPatch(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.recording = False
        self.slip_time_s = self.slip_distance_m = 0.0
        self.slip_samples = self.samples = self.tipped = 0
        self.first_slip_t = self.first_detection_t = None
        self.last_slip_stamp = None
        self.truth = None
        self.truth_distance_m = 0.0
        self.limits = None
        self.min_mu = math.inf
        self.exit_t = None
        self.recovered_t = None
        self.rows = []
        self.enabled = False
        self.odom = None
        rospy.Subscriber('sim/wheel_slip', WheelSlip, self.on_slip, queue_size=500)
        rospy.Subscriber('sim/tip_over', TipOver, self.on_tip, queue_size=10)
        rospy.Subscriber('sim/ground_truth', Odometry, self.on_truth, queue_size=500)
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=50)
        rospy.Subscriber('kiwi_controller/limits', Limits, self.on_limits, queue_size=500)
        rospy.Subscriber('kiwi_controller/wheel_states', WheelStates, self.on_wheels, queue_size=10)
        self.friction_markers = None
        self.armed = False
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=10)
        rospy.Subscriber('kiwi_controller/friction_markers', MarkerArray, self.on_friction_markers, queue_size=5)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=10)

    def on_slip(self, m):
        with self.lock:
            if not self.recording:
                return
            t = m.header.stamp.to_sec()
            self.samples += 1
            if any(m.slipping):
                self.slip_samples += 1
                if self.last_slip_stamp is not None:
                    self.slip_time_s += t - self.last_slip_stamp
                if self.first_slip_t is None:
                    self.first_slip_t = t
            self.last_slip_stamp = t
            if m.tipped_over:
                self.tipped += 1
            speed = 0.0 if self.truth is None else math.hypot(self.truth.twist.twist.linear.x,
                                                               self.truth.twist.twist.linear.y)
            mu = self.limits.friction_coefficient_in_use if self.limits is not None else float('nan')
            self.rows.append((t, speed, mu, int(bool(self.limits and self.limits.slip_detected)))
                             + tuple(int(s) for s in m.slipping) + tuple(m.slip_speed_mps))

    def on_tip(self, m):
        with self.lock:
            self.tipped += 1

    def on_truth(self, m):
        with self.lock:
            if self.recording and self.truth is not None:
                p, q = m.pose.pose.position, self.truth.pose.pose.position
                step = math.hypot(p.x - q.x, p.y - q.y)
                self.truth_distance_m += step
                if self.rows and any(self.rows[-1][4:7]):  # the latest wheel_slip sample slipped
                    self.slip_distance_m += step
            self.truth = m

    def on_odom(self, m):
        self.odom = m

    def on_limits(self, m):
        with self.lock:
            self.limits = m
            if not self.recording:
                return
            t = m.header.stamp.to_sec()
            self.min_mu = min(self.min_mu, m.friction_coefficient_in_use)
            if m.slip_detected and self.first_detection_t is None and self.first_slip_t is not None:
                self.first_detection_t = t
            if self.exit_t is None and self.truth is not None and \
                    self.truth.pose.pose.position.x > PATCH_END_X + BASE_RADIUS_M:
                self.exit_t = t
            if self.exit_t is not None and self.recovered_t is None and \
                    m.friction_coefficient_in_use >= 0.95 * self.configured:
                self.recovered_t = t

    def on_diagnostics(self, m):
        for s in m.status:
            if s.name.endswith('friction'):
                self.armed = any(kv.key == 'detector armed' and kv.value == 'yes' for kv in s.values)

    def on_friction_markers(self, m):
        self.friction_markers = m

    def on_wheels(self, m):
        self.enabled = len(m.statusword) == 3 and all((w & 0x6F) == 0x27 for w in m.statusword)

    def test_patch(self):
        expect = rospy.get_param('~expect')
        self.assertIn(expect, ('on', 'off'))
        slip_bound_s = float(rospy.get_param('~slip_bound_s'))
        recovery_bound_s = float(rospy.get_param('~recovery_bound_s'))
        self.configured = float(rospy.get_param('/kiwi_sim/robot/friction_coefficient'))
        regions = rospy.get_param('/kiwi_sim/sim/friction_regions')
        self.assertEqual(len(regions), 1)
        self.assertAlmostEqual(float(regions[0]['mu']), 0.12)
        self.assertTrue(wait_for(lambda: self.limits is not None and self.truth is not None, READY_TIMEOUT_S),
                        'no Limits / ground truth')
        self.assertTrue(wait_for(lambda: self.enabled, 10.0), 'the drives are not Operation enabled')
        # The detector arms once it has learnt the IMU's biases standing still (docs/estimation.md).
        self.assertTrue(wait_for(lambda: self.armed, 10.0), 'the slip detector did not arm ("friction" diagnostics)')
        self.assertAlmostEqual(self.limits.friction_coefficient_in_use, self.configured, delta=1e-9)

        rate = rospy.Rate(50.0)
        t0 = rospy.get_time()
        with self.lock:
            self.recording = True
        end = sum(d for _, d in ROUTE)
        while not rospy.is_shutdown():
            t = rospy.get_time() - t0
            if t >= end:
                break
            elapsed, twist = 0.0, (0.0, 0.0, 0.0)
            for tw, d in ROUTE:
                if t < elapsed + d:
                    twist = tw
                    break
                elapsed += d
            c = Twist()
            c.linear.x, c.linear.y, c.angular.z = twist
            self.cmd.publish(c)
            rate.sleep()
        self.cmd.publish(Twist())
        at_rest = lambda: self.truth is not None and math.hypot(self.truth.twist.twist.linear.x,  # noqa: E731
                                                                 self.truth.twist.twist.linear.y) < 1e-3
        self.assertTrue(wait_for(at_rest, 5.0), 'the robot did not come to rest')
        if expect == 'on':
            # The recovery: from the lowest mu in use at the recovery rate, plus 2 s of margin.
            wait_for(lambda: self.recovered_t is not None, recovery_bound_s + 2.0)
        with self.lock:
            self.recording = False
            p, o = self.truth.pose.pose.position, self.odom.pose.pose.position
            odom_error = math.hypot(p.x - o.x, p.y - o.y)
            delay = None if self.first_detection_t is None else self.first_detection_t - self.first_slip_t
            recovered = None if self.recovered_t is None or self.exit_t is None else self.recovered_t - self.exit_t
            print('SLIP PATCH: estimate %s: slip time %.3f s (%d of %d samples), %.3f m driven slipping of %.2f m, '
                  'detection delay %s, min mu in use %.3f (configured %.3f), recovered to 95 %% %s after the exit, '
                  'odometry error at rest %.3f m, tip-overs %d'
                  % (expect, self.slip_time_s, self.slip_samples, self.samples, self.slip_distance_m,
                     self.truth_distance_m, 'none' if delay is None else '%.3f s' % delay, self.min_mu,
                     self.configured, 'never' if recovered is None else '%.2f s' % recovered, odom_error,
                     self.tipped))
            csv = rospy.get_param('~csv', '')
            if csv:
                with open(csv, 'w') as f:
                    f.write('t_s,speed_mps,mu_in_use,slip_detected,slipping_1,slipping_2,slipping_3,'
                            'slip_speed_1_mps,slip_speed_2_mps,slip_speed_3_mps\n')
                    for r in self.rows:
                        f.write(','.join('%.4f' % v if isinstance(v, float) else str(v) for v in r) + '\n')
        self.assertGreater(self.samples, 100, 'too few sim/wheel_slip samples')
        # rviz: the friction text above the robot, the slip event on the path where it rose (the
        # detector runs with the estimate off too: only the limits ignore it).
        self.assertTrue(wait_for(lambda: self.friction_markers is not None, 2.0), 'no kiwi_controller/friction_markers')
        text, events = self.friction_markers.markers
        self.assertEqual((text.ns, text.header.frame_id, text.type), ('friction', 'base_link', Marker.TEXT_VIEW_FACING))
        self.assertTrue(text.text.startswith('mu ') and text.text.split('\n')[0].endswith(' / %.3f' % self.configured), text.text)
        self.assertEqual((events.ns, events.header.frame_id, events.type, events.action),
                         ('slip_events', 'odom', Marker.SPHERE_LIST, Marker.ADD))
        self.assertGreaterEqual(len(events.points), 1)
        self.assertTrue(1.2 <= events.points[0].x <= 3.5, 'the first slip event at x %.2f, not on the patch'
                        % events.points[0].x)
        print('SLIP PATCH: %d slip events drawn, the first at (%.2f, %.2f)'
              % (len(events.points), events.points[0].x, events.points[0].y))
        self.assertEqual(self.tipped, 0, 'tipped over')
        self.assertGreater(self.truth_distance_m, 4.0)
        if expect == 'on':
            self.assertIsNotNone(delay, 'the slip was not detected')
            self.assertLess(self.min_mu, 0.9 * self.configured, 'the limits were not lowered')
            # Where the .test asks: mu in use came down to about the patch's (the estimate is the
            # force transmitted while slipping, not a lower figure of a biased accelerometer).
            min_mu_at_most = rospy.get_param('~min_friction_at_most', None)
            if min_mu_at_most is not None:
                self.assertLessEqual(self.min_mu, float(min_mu_at_most))
            self.assertLessEqual(self.slip_time_s, slip_bound_s)
            self.assertIsNotNone(recovered, 'mu in use did not recover to 95 % of the configured')
            self.assertLessEqual(recovered, recovery_bound_s)
        else:
            self.assertAlmostEqual(self.min_mu, self.configured, delta=1e-9)
            self.assertGreater(self.slip_time_s, slip_bound_s, 'without the estimate the route should slip longer')


if __name__ == '__main__':
    rospy.init_node('slip_patch_test')
    rostest.rosrun('kiwi_controller', 'slip_patch_test', SlipPatch)

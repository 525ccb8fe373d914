#!/usr/bin/python3
"""The mobile manipulator driven hard while its mass moves (mobile_manipulator_live.test,
mobile_manipulator_stale.test): launch/mobile_manipulator.launch, the arm on
test/node/mobile_manipulator_arm_trajectory.yaml (held forward 6 s; the drive starts as the
arm starts to swing: out to the right over 4 s, the forearm folded up and stretched again,
held, forward again 13-17 s into the drive),
the robot's own μ 0.26 and friction_safety 0.58, wall-clock time.

The drive: a seeded sequence of segments, each a twist beyond the limits (|v| = 1.5 m/s, the
robot's top speed is 1.155; |omega| <= 1.5 rad/s, random heading) held 0.7-1.5 s, and every
second segment the reversal of the one before (hard braking through zero), so the limiter
rides the acceleration-space boundary. payload_at_s (6 s) into the drive 20 kg appear high on
the robot at (0, -0.15, 1.0) in base_link, published on sim/payload (the simulator's truth) and
kiwi_controller/payload (what the node is told; with live_mass_properties false it does not
listen). Why there: off-centre towards the edge between wheels 2 and 3 (the side the arm
stretches to) it unloads wheel 1, which carries 2/3 of any x force. 20 kg at
(0.05, -0.05, 0.8) is hidden by the motors and the safety factor: the stale model used at
most 0.77 of μ (0.81 with friction_safety 0.9), no slip; the motors' 24 N per wheel bind
before friction at any but a light wheel.

Measured: slipping samples on sim/wheel_slip and the slip time (the sum of the sample
periods with a wheel slipping), tip-overs (sim/tip_over and the flag), the friction used
(max |drive force| / (μ load)), the model in kiwi_controller/limits, the share of Limits
samples with the acceleration scaled (sigma < 1: the limiter at the boundary), the top
ground-truth speed. Printed as "SCENARIO: ...".

Both: > 50 wheel_slip samples per second, top speed > 0.6 m/s, > 20 % of Limits scaled.
~expect live: 0 slipping samples, no tip-over, Limits masses exactly {45, 65} (45 + the payload)
and the CoG at the end (the arm forward again) (2.46 + m px, 0.74 + m py, 17.75 + m pz) / 65
(1e-9).
~expect stale: the same seed slips or tips (slip time > 0 or a tip-over), the model stays
the start-up one (base_link's <inertial>, 37 kg, throughout).
"""
import math
import os
import random
import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import InertiaStamped, Twist
from kiwi_controller.msg import Limits, TipOver, WheelSlip, WheelStates
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
from ros_test_support import wait_for  # noqa: E402

READY_TIMEOUT_S = 25.0
ARM_HOLD_S = 6.0  # test/node/mobile_manipulator_arm_trajectory.yaml: held stretched forward until then
ARM_MASS = 45.0                      # config/ethon_arm.urdf
ARM_FORWARD_MOMENT = (2.46, 0.74, 17.75)  # sum m r at q = 0 [kg m] (live_mass_test.py)


class Scenario(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.samples = self.slip_samples = self.tipped = 0
        self.slip_time_s = 0.0
        self.last_slip_stamp = None
        self.max_slip_mps = 0.0
        self.max_use = 0.0  # max over wheels and samples of |drive force| / (mu load)
        self.min_load_N = math.inf
        self.mu = float(rospy.get_param('/kiwi_sim/robot/friction_coefficient'))
        self.first_slip = None
        self.tip_msg = None
        self.limits = None
        self.limits_n = self.limits_scaled = 0
        self.masses = set()
        self.max_speed = 0.0
        self.arm_t = None
        self.recording = False
        rospy.Subscriber('sim/wheel_slip', WheelSlip, self.on_slip, queue_size=500)
        rospy.Subscriber('sim/tip_over', TipOver, self.on_tip, queue_size=10)
        rospy.Subscriber('kiwi_controller/limits', Limits, self.on_limits, queue_size=200)
        rospy.Subscriber('sim/ground_truth', Odometry, self.on_truth, queue_size=200)
        rospy.Subscriber('joint_states', JointState, self.on_joints, queue_size=200)
        self.enabled = False
        rospy.Subscriber('kiwi_controller/wheel_states', WheelStates, self.on_wheels, queue_size=10)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=10)
        self.sim_payload = rospy.Publisher('sim/payload', InertiaStamped, queue_size=10)
        self.node_payload = rospy.Publisher('kiwi_controller/payload', InertiaStamped, queue_size=10)

    def on_slip(self, m):
        with self.lock:
            if not self.recording:
                return
            self.samples += 1
            t = m.header.stamp.to_sec()
            for f, n in zip(m.drive_force_N, m.load_N):
                self.min_load_N = min(self.min_load_N, n)
                if n > 0.0:
                    self.max_use = max(self.max_use, abs(f) / (self.mu * n))
            if any(m.slipping):
                self.slip_samples += 1
                if self.last_slip_stamp is not None:
                    self.slip_time_s += t - self.last_slip_stamp
                self.max_slip_mps = max([self.max_slip_mps] + [abs(s) for s in m.slip_speed_mps])
                if self.first_slip is None:
                    self.first_slip = (t - self.t0, list(m.slipping), list(m.drive_force_N), list(m.load_N))
            if m.tipped_over:
                self.tipped += 1
            self.last_slip_stamp = t

    def on_tip(self, m):
        with self.lock:
            self.tipped += 1
            self.tip_msg = m

    def on_limits(self, m):
        with self.lock:
            self.limits = m
            if self.recording:
                self.limits_n += 1
                self.masses.add(round(m.mass, 9))
                if m.sigma < 1.0 - 1e-6:
                    self.limits_scaled += 1

    def on_truth(self, m):
        if self.recording:
            self.max_speed = max(self.max_speed, math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y))

    def on_joints(self, m):
        if 'shoulder_yaw_joint' in m.name:
            self.arm_t = m.header.stamp.to_sec()
            self.arm_q = dict(zip(m.name, m.position))

    def on_wheels(self, m):
        # CiA 402 "Operation enabled" on all three drives (statusword & 0x6F == 0x27).
        self.enabled = len(m.statusword) == 3 and all((w & 0x6F) == 0x27 for w in m.statusword)

    def segments(self, rng, duration_s):
        out, t = [], 0.0
        while t < duration_s:
            heading = 2.0 * math.pi * rng.random()
            w = 1.5 * (2.0 * rng.random() - 1.0)
            hold = 0.7 + 0.8 * rng.random()
            twist = (1.5 * math.cos(heading), 1.5 * math.sin(heading), w)
            out.append((t, twist))
            t += hold
            out.append((t, tuple(-c for c in twist)))  # the reversal
            t += 0.7 + 0.8 * rng.random()
        return out

    def test_scenario(self):
        expect = rospy.get_param('~expect')
        seed = int(rospy.get_param('~seed', 3))
        duration_s = float(rospy.get_param('~duration_s', 22.0))
        payload_at_s = float(rospy.get_param('~payload_at_s', 6.0))
        pm = float(rospy.get_param('~payload_mass', 20.0))
        pc = [float(v) for v in rospy.get_param('~payload_com', [0.0, -0.15, 1.0])]
        self.assertIn(expect, ('live', 'stale'))

        self.assertTrue(wait_for(lambda: self.limits is not None and self.arm_t is not None
                                  and self.sim_payload.get_num_connections() > 0, READY_TIMEOUT_S),
                        'no Limits / arm joint_states / sim/payload subscriber')
        if expect == 'live':
            self.assertTrue(wait_for(lambda: self.node_payload.get_num_connections() > 0, 5.0),
                            'the node does not listen on kiwi_controller/payload')
        else:
            self.assertEqual(self.node_payload.get_num_connections(), 0)
        start_mass = self.limits.mass
        if expect == 'live':
            self.assertAlmostEqual(start_mass, ARM_MASS, delta=1e-9)
        self.assertTrue(wait_for(lambda: self.enabled, 10.0), 'the drives are not Operation enabled')
        # The drive starts as the arm starts to swing (its trajectory's 6 s hold ends), so the
        # arm's phase in the drive is the same whatever the start-up took.
        self.assertLess(abs(self.arm_q['shoulder_yaw_joint']), 1e-9,
                        'the arm moved before the stack was up: %s' % self.arm_q)
        self.assertTrue(wait_for(lambda: abs(self.arm_q['shoulder_yaw_joint']) > 1e-3, ARM_HOLD_S + 2.0),
                        'the arm did not start to swing')

        rng = random.Random(seed)
        plan = self.segments(rng, duration_s)
        payload = InertiaStamped()
        payload.header.frame_id = 'base_link'
        payload.inertia.m = pm
        payload.inertia.com.x, payload.inertia.com.y, payload.inertia.com.z = pc
        sent_payload = False
        rate = rospy.Rate(50.0)
        self.t0 = rospy.get_time()
        with self.lock:
            self.recording = True
        i = 0
        while not rospy.is_shutdown():
            t = rospy.get_time() - self.t0
            if t >= duration_s:
                break
            while i + 1 < len(plan) and plan[i + 1][0] <= t:
                i += 1
            if not sent_payload and t >= payload_at_s:
                payload.header.stamp = rospy.Time.now()
                self.sim_payload.publish(payload)
                self.node_payload.publish(payload)
                sent_payload = True
            c = Twist()
            c.linear.x, c.linear.y, c.angular.z = plan[i][1]
            self.cmd.publish(c)
            rate.sleep()
        self.cmd.publish(Twist())
        self.assertTrue(wait_for(lambda: self.limits.measured_twist.x ** 2 + self.limits.measured_twist.y ** 2 < 1e-4,
                                  5.0), 'did not stop')
        with self.lock:
            self.recording = False
            last = self.limits
        print('SCENARIO %s: seed %d, %.0f s, %d segments, %g kg at (%g, %g, %g) after %g s: %d slipping samples of %d on sim/wheel_slip, slip time %.3f s, '
              'max slip speed %.3f m/s, %d tip-over, friction used up to %.3f of mu (mu %g), least wheel load %.1f N; max ground-truth speed %.3f m/s; Limits: %d samples, '
              '%.0f %% with the acceleration scaled (sigma < 1), masses %s, last CoG (%.5f, %.5f, %.5f)'
              % (expect, seed, duration_s, len(plan), pm, pc[0], pc[1], pc[2], payload_at_s,
                 self.slip_samples, self.samples, self.slip_time_s, self.max_slip_mps, self.tipped, self.max_use, self.mu, self.min_load_N,
                 self.max_speed,
                 self.limits_n, 100.0 * self.limits_scaled / max(self.limits_n, 1), sorted(self.masses),
                 last.cog.x, last.cog.y, last.cog.z))
        if self.first_slip:
            print('SCENARIO %s: first slipping sample at %.3f s: slipping %s, drive forces %s N, loads %s N'
                  % ((expect,) + self.first_slip))
        if self.tip_msg:
            print('SCENARIO %s: tip-over: wheel %d lifted, CoG acceleration (%.3f, %.3f) m/s^2'
                  % (expect, self.tip_msg.wheel, self.tip_msg.cog_acceleration.x, self.tip_msg.cog_acceleration.y))

        # The scenario was hard in both runs: fast, and the limiter at the boundary.
        self.assertGreater(self.samples, 50 * duration_s, 'sim/wheel_slip came at less than half its 100 Hz')
        self.assertGreater(self.max_speed, 0.6)
        self.assertGreater(self.limits_scaled, 0.2 * self.limits_n)
        if expect == 'live':
            self.assertEqual(self.slip_samples, 0)
            self.assertEqual(self.tipped, 0)
            self.assertEqual(sorted(self.masses), [ARM_MASS, ARM_MASS + pm])
            self.assertAlmostEqual(last.mass, ARM_MASS + pm, delta=1e-9)
            q = self.arm_q
            if abs(q['shoulder_yaw_joint']) < 1e-12 and abs(q['elbow_joint']) < 1e-12:
                m = ARM_MASS + pm
                want = [(ARM_FORWARD_MOMENT[k] + pm * pc[k]) / m for k in range(3)]
                for got, w in zip((last.cog.x, last.cog.y, last.cog.z), want):
                    self.assertAlmostEqual(got, w, delta=1e-9)
            else:
                self.fail('the arm has not reached its last waypoint: %s' % q)
        else:
            self.assertEqual(sorted(self.masses), [round(start_mass, 9)])
            self.assertTrue(self.slip_time_s > 0.0 or self.tipped > 0,
                            'the stale model neither slipped nor tipped: %d slipping samples, %d tip-over'
                            % (self.slip_samples, self.tipped))


if __name__ == '__main__':
    rospy.init_node('mobile_manipulator_scenario_test')
    rostest.rosrun('kiwi_controller', 'mobile_manipulator_scenario', Scenario)

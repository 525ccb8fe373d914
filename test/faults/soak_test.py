#!/usr/bin/python3
"""Random teleop soak of the whole stack (soak.test): the node, the simulator, wall-clock time.

A seeded teleop publishes cmd_vel at 50 Hz: piecewise-constant twists up to 1.5 m/s and
3 rad/s held 0.2-2 s each, bursts at 1 kHz, NaN / Inf / 1e30 values, silences past the
0.5 s timeout. Asserted over ~duration_s: no slipping sample on sim/wheel_slip, no tip-over,
the node alive (its pid answers, wheel_states keep coming), no ERROR in its diagnostics, its
resident memory growing < 1 MB from 30 s on. Prints "SOAK: ..." with the counts; the same
seed with force_limits:=false gives the old behaviour's.
"""
import math
import random
import time
import unittest
import xmlrpc.client

import rosgraph
import rosnode
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from kiwi_controller.msg import TipOver, WheelSlip, WheelStates

NODE = '/kiwi_controller'
WARM_UP_S = 30.0             # RSS reference: allocation after start-up is what counts
RSS_GROWTH_LIMIT_KB = 1024
READY_TIMEOUT_S = 20.0


def node_pid(name):
    api = rosnode.get_api_uri(rosgraph.Master('/soak_test'), name)
    code, _, pid = xmlrpc.client.ServerProxy(api).getPid('/soak_test')
    return pid if code == 1 else None


def rss_kb(pid):
    with open('/proc/%d/status' % pid) as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return None


class Teleop:
    """The command stream, one decision per hold: a twist, sometimes a bad value, a silence or a burst."""

    def __init__(self, seed):
        self.rng = random.Random(seed)
        self.twist = (0.0, 0.0, 0.0)
        self.hold_until = self.silent_until = self.burst_until = 0.0
        self.sent = self.bad = self.silences = self.bursts = 0

    def next(self, now):
        if now >= self.hold_until:
            r = self.rng
            self.hold_until = now + 0.2 + 1.8 * r.random()
            speed, heading = 1.5 * math.sqrt(r.random()), 2.0 * math.pi * r.random()
            twist = [speed * math.cos(heading), speed * math.sin(heading), 3.0 * (2.0 * r.random() - 1.0)]
            pick = r.random()
            if pick < 0.05:
                twist[r.randrange(3)] = float('nan') if pick < 0.02 else float('inf') if pick < 0.035 else 1e30
                self.bad += 1
            elif pick < 0.10:
                self.silent_until = now + 0.6 + 0.9 * r.random()
                self.silences += 1
            elif pick < 0.15:
                self.burst_until = now + 0.2
                self.bursts += 1
            self.twist = tuple(twist)
        if now < self.silent_until:
            return None, 0.02
        return self.twist, 0.001 if now < self.burst_until else 0.02


class Soak(unittest.TestCase):
    def setUp(self):
        self.slip_samples = self.samples = self.tipped = 0
        self.worst_slip = None
        self.errors = []
        self.last_wheel_states = 0.0
        rospy.Subscriber('sim/wheel_slip', WheelSlip, self.on_slip, queue_size=200)
        rospy.Subscriber('sim/tip_over', TipOver, self.on_tip, queue_size=10)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        rospy.Subscriber('kiwi_controller/wheel_states', WheelStates, self.on_wheel_states, queue_size=10)
        self.cmd = rospy.Publisher('cmd_vel', Twist, queue_size=100)

    def on_slip(self, msg):
        self.samples += 1
        if any(msg.slipping):
            self.slip_samples += 1
            if self.worst_slip is None:
                self.worst_slip = (msg.header.stamp.to_sec(), list(msg.drive_force_N), list(msg.load_N))
        if msg.tipped_over:
            self.tipped += 1

    def on_tip(self, msg):
        self.tipped += 1

    def on_diagnostics(self, msg):
        for s in msg.status:
            if s.name.startswith('kiwi_controller') and s.level == DiagnosticStatus.ERROR:
                self.errors.append('%s: %s' % (s.name, s.message))

    def on_wheel_states(self, msg):
        self.last_wheel_states = time.monotonic()

    def test_random_teleop(self):
        duration_s = float(rospy.get_param('~duration_s', 300.0))
        seed = int(rospy.get_param('~seed', 7))
        force_limits = bool(rospy.get_param('~force_limits', True))
        deadline = time.monotonic() + READY_TIMEOUT_S
        while self.last_wheel_states == 0.0 and time.monotonic() < deadline:
            time.sleep(0.05)
        self.assertGreater(self.last_wheel_states, 0.0, 'no kiwi_controller/wheel_states within %g s' % READY_TIMEOUT_S)
        pid = node_pid(NODE)
        self.assertIsNotNone(pid, 'the node does not answer getPid')
        time.sleep(1.0)  # the drives' enable sequence
        teleop = Teleop(seed)
        start = time.monotonic()
        rss_ref = rss_max = None
        next_rss = start + WARM_UP_S
        self.slip_samples = self.samples = 0
        while time.monotonic() - start < duration_s and not rospy.is_shutdown():
            now = time.monotonic() - start
            twist, period = teleop.next(now)
            if twist is not None:
                msg = Twist()
                msg.linear.x, msg.linear.y, msg.angular.z = twist
                self.cmd.publish(msg)
            time.sleep(period)
            if time.monotonic() >= next_rss:
                rss = rss_kb(pid)
                self.assertIsNotNone(rss, 'kiwi_controller_node (pid %d) is gone' % pid)
                rss_ref = rss if rss_ref is None else rss_ref
                rss_max = rss if rss_max is None else max(rss_max, rss)
                next_rss += 10.0
        self.cmd.publish(Twist())
        time.sleep(1.0)
        rss_end = rss_kb(pid)
        print('SOAK: %.0f s of random teleop (seed %d, force_limits %s): %d slipping samples of %d on sim/wheel_slip, '
              '%d tip-over; %d bad commands, %d silences, %d bursts; node RSS %s kB at %g s, max %s, end %s kB'
              % (duration_s, seed, force_limits, self.slip_samples, self.samples, self.tipped, teleop.bad,
                 teleop.silences, teleop.bursts, rss_ref, WARM_UP_S, rss_max, rss_end))
        if self.worst_slip:
            print('SOAK: first slipping sample at %.3f s: drive forces %s N, loads %s N' % self.worst_slip)
        self.assertIsNotNone(rss_end, 'kiwi_controller_node (pid %d) is gone' % pid)
        self.assertEqual(node_pid(NODE), pid, 'the node was restarted')
        self.assertLess(time.monotonic() - self.last_wheel_states, 0.5, 'wheel_states stopped')
        self.assertGreater(self.samples, 50 * duration_s, 'sim/wheel_slip came at less than half its 100 Hz')
        self.assertGreater(teleop.bad + teleop.silences + teleop.bursts, 0)
        self.assertEqual(self.errors[:3], [], 'diagnostics errors')
        self.assertEqual(self.tipped, 0)
        # A run shorter than the warm-up has no reference; any run of the soak's length must have one.
        if duration_s > WARM_UP_S + 10.0:
            self.assertIsNotNone(rss_ref, 'no RSS sample after the %g s warm-up' % WARM_UP_S)
        if rss_ref is not None:
            self.assertLess(rss_max - rss_ref, RSS_GROWTH_LIMIT_KB, 'RSS grew from %d to %d kB' % (rss_ref, rss_max))
        if force_limits:
            self.assertEqual(self.slip_samples, 0)


if __name__ == '__main__':
    rospy.init_node('soak_test')
    rostest.rosrun('kiwi_controller', 'soak', Soak)

#!/usr/bin/python3
"""Replays a recorded bag (test/bags/) into kiwi_controller_node + kiwi_sim and checks
every message (docs/faults.md "Recorded bags").

Time: the node's control loop, cmd_vel time-out and fault supervision run on the steady
clock (CLOCK_MONOTONIC), not ROS time, so simulated time (rosbag play --clock,
use_sim_time) would not slow or pause them: the bag is played in wall-clock time with the
simulator in wall-clock mode (publish_clock false), as `rosbag play` without --clock does.
The test plays the bag itself (rosbag API, each message at its recorded offset from the
first) so that playback starts when the drives are operational (a condition, not a
delay) and every check knows when each bag event happened.

Checked on every message:
  kiwi_controller/wheel_states  every rim reference within robot/max_wheel_speed
  kiwi_controller/limits        limited_accel inside every published acceleration half-space,
                                limited_twist inside every velocity half-space
  sim/wheel_slip, sim/tip_over  (~no_slip) no wheel slips; never a tip-over
  /diagnostics, wheel_states    keep coming (gaps bounded): the node never dies
Per bag event (derived from the bag's own messages):
  commanded stop, cmd_vel time-out     at rest within the core's braking distance + 3 cm
  servo fault                          CAN bus diagnostics ERROR within its bound; every
                                       reference zero before the recovery, and
                                       - encoder fault (the drive's statusword: Fault reaction
                                         active, for no longer than ramp + hold, then Fault) and
                                         heartbeat loss (the drive still receives): the robot
                                         (ground truth) at rest within the core's distance
                                         + 3 cm, and still there at the recovery;
                                       - restart (one wheel unpowered): the healthy wheels at
                                         rest within 3 x the core's distance + 3 cm;
                                       recovery within its bound (encoder: after the drive's
                                       ramp + hold), then resumption
  lossy / noisy bus                    the robot keeps its speed
"""
import json
import math
import os
import subprocess
import threading
import time
import unittest

import rosbag
from catkin.find_in_workspaces import find_in_workspaces
import rosnode
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from kiwi_controller.msg import Limits, TipOver, WheelSlip, WheelStates
from nav_msgs.msg import Odometry
from std_msgs.msg import String

NODE = '/kiwi_controller'
TIMEOUT_S = 0.5            # the node's cmd_vel_timeout_s (config/controller.yaml default)
STOP_MARGIN_M = 0.03       # velocity-loop lag (~30 ms) + one control period at <= 1 m/s, as the gtests
FAULT_STOP_FACTOR = 3.0    # one wheel unpowered: measured up to 2.46 x the core's distance (test_fault_reactions)
REST_SPEED_MPS = 5e-3      # "at rest" on ground truth
REST_ANGULAR_RADPS = 1e-2
FAULT_REST_SPEED_MPS = 0.02     # "at rest" after a fault reaction (ground truth)
FAULT_REST_ANGULAR_RADPS = 0.05  # |omega|: 1.5 cm/s at the rims (base radius 0.3 m)
# Bounds of the fault reactions seen through ROS (diagnostic_period 0.1 s in the .test):
# detection (docs/faults.md) + one diagnostics period + 50 ms of ROS and simulator latency
# (the simulator applies an injection within 10 ms).
DIAG_PERIOD_S = 0.1
ROS_LATENCY_S = 0.05
FAULT_BOUNDS = {  # kind: (seconds to ERROR after injection, seconds to recovery after the cause ends)
    # encoder: after the cause ends, a refused reset is retried (0.2 s), then enable (6
    # periods); the amplifier's fault reaction can outlast the cause: see encoder_recovery_bound.
    'encoder': (0.01 + DIAG_PERIOD_S + ROS_LATENCY_S, 0.2 + 0.06 + DIAG_PERIOD_S + ROS_LATENCY_S),
    'overcurrent': (0.01 + DIAG_PERIOD_S + ROS_LATENCY_S, 0.2 + 0.06 + DIAG_PERIOD_S + ROS_LATENCY_S),
    'silence': (0.3 + 0.1 + 0.01 + DIAG_PERIOD_S + ROS_LATENCY_S, 0.1 + 0.02 + DIAG_PERIOD_S + ROS_LATENCY_S),
    'restart': (0.0 + 0.01 + DIAG_PERIOD_S + ROS_LATENCY_S, 0.1 + 0.08 + DIAG_PERIOD_S + ROS_LATENCY_S),
}

# The amplifiers' fault reaction (firmware/src/kiwi_servo.c, CiA 402 "Fault reaction active"):
# for a fault in quick_stop_fault_mask the drive keeps its power stage on, ramps its rim to
# zero at a_min, holds standstill for ceil(1000 top rim speed / a_min) + 100 ms (1709 ms for
# Ethon), and only then opens its bridge and enters Fault; other faults open it at once. The
# master sends no reset in Fault reaction active (src/master/can_master.cpp), so its first
# reset goes out as soon as TPDO1 shows Fault. The simulator commissions it
# (SimulatedRobot::amplifierConfigFor) with the firmware's default mask: encoder fault (the
# ramp then runs on the back-EMF speed, and takes the master's braking target where that is
# nearer standstill), RPDO watchdog, following error.
REACTION_SLACK_S = 0.01 + 0.02  # injection applied (<= 10 ms); TPDO1 one SYNC behind + one period
SW_STATE_MASK, SW_FAULT, SW_FAULT_REACTION_ACTIVE = 0x4F, 0x08, 0x0F  # kiwi_canopen.h
# statusword & 0x6F of Fault and of the states a fault reset leads through (CiA 402): Fault,
# Switch on disabled (0x40, mask 0x4F), Ready to switch on, Switched on, Operation enabled.
AFTER_REACTION_STATES = (0x08, 0x28, 0x40, 0x60, 0x21, 0x23, 0x27)


def fault_reaction_hold_s(top_rim_speed_mps, a_min):
    return (math.ceil(1000.0 * top_rim_speed_mps / a_min) + 100.0) / 1000.0


def fault_kind(text):
    return text.split()[0]


def fault_args(text):
    return {k: float(v) for k, v in (w.split('=') for w in text.split()[1:])}


def valid(m):
    """The bags' bad commands are NaN/Inf or far beyond the absurd-command bound
    (11.5 m/s, 33.3 rad/s for Ethon); their good ones are below 1 m/s and 3 rad/s."""
    v = (m.linear.x, m.linear.y, m.angular.z)
    return all(math.isfinite(x) for x in v) and math.hypot(v[0], v[1]) < 5.0 and abs(v[2]) < 10.0


class Recorder:
    def __init__(self):
        self.lock = threading.Lock()
        self.gt = []         # (t, x, y, speed, |wz|)
        self.wheels = []     # (t, refs, statuswords)
        self.limits = 0
        self.limit_violations = []
        self.slips = 0
        self.slip_messages = 0
        self.tip_overs = []
        self.bus_diag = []   # (t, level, message)
        self.loop_diag = []  # (t, {key: value})
        self.applied = []    # (t, text)
        self.modes = []      # (t, drive mode) from the "command" diagnostics
        self.max_ref = 0.0
        rospy.Subscriber('sim/ground_truth', Odometry, self.on_gt, queue_size=200)
        rospy.Subscriber('kiwi_controller/wheel_states', WheelStates, self.on_wheels, queue_size=200)
        rospy.Subscriber('kiwi_controller/limits', Limits, self.on_limits, queue_size=500)
        rospy.Subscriber('sim/wheel_slip', WheelSlip, self.on_slip, queue_size=200)
        rospy.Subscriber('sim/tip_over', TipOver, self.on_tip, queue_size=10)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diag, queue_size=100)
        rospy.Subscriber('sim/fault_applied', String, self.on_applied, queue_size=10)

    @staticmethod
    def now():
        return time.monotonic()

    def on_gt(self, m):
        t = m.twist.twist
        with self.lock:
            self.gt.append((self.now(), m.pose.pose.position.x, m.pose.pose.position.y,
                            math.hypot(t.linear.x, t.linear.y), abs(t.angular.z), t.linear.x, t.linear.y, t.angular.z))

    def on_wheels(self, m):
        with self.lock:
            self.wheels.append((self.now(), list(m.reference_velocity_mps), list(m.statusword),
                                list(m.measured_velocity_mps)))
            self.max_ref = max([self.max_ref] + [abs(r) for r in m.reference_velocity_mps])

    def on_limits(self, m):
        a = (m.limited_accel.x, m.limited_accel.y, m.limited_accel.z)
        v = (m.limited_twist.x, m.limited_twist.y, m.limited_twist.z)
        bad = []
        for space, x in (('acceleration', a), ('velocity', v)):
            for h in (m.acceleration_space if space == 'acceleration' else m.velocity_space):
                excess = sum(n * xi for n, xi in zip(h.normal, x)) - h.offset
                if excess > 1e-6 * (1.0 + abs(h.offset)):
                    bad.append('%s row kind %d wheel %d exceeded by %.3g (projected %s)'
                               % (space, h.kind, h.wheel, excess, m.projected))
        with self.lock:
            self.limits += 1
            if bad:
                self.limit_violations.append(bad)

    def on_slip(self, m):
        with self.lock:
            self.slip_messages += 1
            if any(m.slipping):
                self.slips += 1

    def on_tip(self, m):
        with self.lock:
            self.tip_overs.append(m.wheel)

    def on_diag(self, m):
        t = self.now()
        with self.lock:
            for s in m.status:
                if s.name.endswith('CAN bus'):
                    self.bus_diag.append((t, s.level, s.message))
                elif s.name.endswith('control loop'):
                    self.loop_diag.append((t, {kv.key: kv.value for kv in s.values}))
                elif s.name.endswith(': command'):
                    self.modes.append((t, s.message))

    def on_applied(self, m):
        with self.lock:
            self.applied.append((self.now(), m.data))


def wait_for(condition, timeout_s, what):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not rospy.is_shutdown():
        if condition():
            return time.monotonic()
        time.sleep(0.005)  # polling a condition that other threads update
    raise AssertionError('timed out after %.1f s waiting for %s' % (timeout_s, what))


def kiwi_design():
    return find_in_workspaces(['libexec'], 'kiwi_controller', 'kiwi_design', first_matching_workspace_only=True)[0]


def braking_distance(vx, vy, wz):
    """The core's braking distance from the twist (vx, vy, wz): eq. (56), v0^2 / (2 a_min)
    with a_min the shortest vector of the xi = 0 section; while turning, the stop
    decelerates v and omega together along the ray -(v, omega), whose linear part is
    smaller, so then v0^2 / (2 a_ray) with a_ray that ray's linear length in the
    acceleration space (kiwi_design reserves), the smaller of its values at the twist and
    at rest."""
    v0 = math.hypot(vx, vy)
    if v0 < 1e-6:
        return 0.0
    a = BagReplay.a_min
    if abs(wz) > 1e-3:
        scale = 100.0  # a request far outside the space: sigma * request = the boundary point
        for velocity in ((vx, vy, wz), (0.0, 0.0, 0.0)):
            out = json.loads(subprocess.check_output(
                [kiwi_design(), 'reserves', '--config', BagReplay.robot_yaml, '--velocity'] +
                ['%.9g' % x for x in velocity] + ['--accel'] + ['%.9g' % (-scale * x) for x in (vx, vy, wz)]))
            a = min(a, math.hypot(out['limited_accel'][0], out['limited_accel'][1]))
    return v0 * v0 / (2.0 * a)


class BagReplay(unittest.TestCase):
    a_min = None

    @classmethod
    def setUpClass(cls):
        rospy.init_node('bag_replay_test', anonymous=True)
        cls.robot_yaml = rospy.get_param('~robot_yaml')
        cls.control_rate_hz = float(rospy.get_param(NODE + '/control_rate_hz'))
        # A restarted drive is commissioned again before it is enabled (docs/can_protocol.md,
        # Commissioning): in the kiwi profile the start-up's 27 SDO transfers
        # (test_recommissioning.cpp, kKiwiTransfers), with the force budget 7 more (0x6076, RPDO3's
        # 0x1402:01/02 and 0x1602's count + 3 entries), 0x1008's 3 segments and the NMT start,
        # one per control period.
        recommissioning = rospy.get_param(NODE + '/drive_commissioning', True)
        force_budget = rospy.get_param(NODE + '/force_limits', True)
        cls.recommissioning_periods = (27 + (7 if force_budget else 0) + 3 + 1) if recommissioning else 0
        report = json.loads(subprocess.check_output([kiwi_design(), 'report', '--config', cls.robot_yaml]))
        cls.a_min = report['accel_min']
        cls.v_max = rospy.get_param(NODE + '/robot/max_wheel_speed')
        # The simulator commissions the amplifiers' hold from its own robot's top rim speed.
        cls.hold_s = fault_reaction_hold_s(rospy.get_param('/kiwi_sim/robot/max_wheel_speed'), cls.a_min)

    def test_replay(self):
        bag_path = rospy.get_param('~bag')
        no_slip = rospy.get_param('~no_slip')
        with rosbag.Bag(bag_path) as bag:
            items = [(t.to_sec(), topic, msg) for topic, msg, t in bag.read_messages()]
        t_first = items[0][0]
        items = [(t - t_first, topic, msg) for t, topic, msg in items]
        rec = Recorder()
        pubs = {'/cmd_vel': rospy.Publisher('/cmd_vel', Twist, queue_size=100),
                '/sim/inject_fault': rospy.Publisher('/sim/inject_fault', String, queue_size=10)}

        def operational():
            with rec.lock:
                return bool(rec.bus_diag) and rec.bus_diag[-1][1] == DiagnosticStatus.OK
        wait_for(operational, 30.0, 'the node to report CAN bus operational')
        wait_for(lambda: all(p.get_num_connections() > 0 for p in pubs.values()), 10.0, 'subscribers')

        start = time.monotonic()
        late_s = 0.0
        for t, topic, msg in items:
            delay = start + t - time.monotonic()
            if delay > 0:
                time.sleep(delay)  # playback pacing, as rosbag play
            late_s = max(late_s, time.monotonic() - (start + t))
            pubs[topic].publish(msg)
        # A stalled player is not the bag: a gap of 0.5 s would be a time-out of its own.
        self.assertLess(late_s, 0.1, 'playback fell %.3f s behind the bag' % late_s)
        end_of_bag = time.monotonic()
        # The bag ends with a stop: wait for rest (ground truth), then 0.5 s more of messages.
        def at_rest():
            with rec.lock:
                return bool(rec.gt) and rec.gt[-1][3] < REST_SPEED_MPS and rec.gt[-1][4] < REST_ANGULAR_RADPS
        wait_for(at_rest, 5.0, 'rest after the bag')
        time.sleep(0.5)  # collect a last stretch of messages at rest
        stop_wall = time.monotonic()

        with rec.lock:
            gt, wheels, bus, loop = list(rec.gt), list(rec.wheels), list(rec.bus_diag), list(rec.loop_diag)
            applied = list(rec.applied)
            modes = list(rec.modes)
            self.report = dict(limits=rec.limits, limit_violations=len(rec.limit_violations),
                               slip_messages=rec.slip_messages, slipping=rec.slips)
            violations = rec.limit_violations[:5]
            tip_overs, slips, limits, max_ref = rec.tip_overs, rec.slips, rec.limits, rec.max_ref

        # --- every message -------------------------------------------------------------
        self.assertGreater(limits, 10.0 * (stop_wall - start), 'too few Limits messages')
        self.assertEqual(violations, [], 'limited_accel / limited_twist outside the published half-spaces')
        self.assertGreater(len(wheels), 50.0 * (stop_wall - start))
        self.assertLessEqual(max_ref, self.v_max + 1e-9, 'a wheel reference beyond max_wheel_speed')
        self.assertEqual(tip_overs, [], 'tip-over')
        if no_slip:
            self.assertEqual(slips, 0, 'wheel slip on a bag the limiter can honour')
        self.assertGreater(rec.slip_messages, 50.0 * (stop_wall - start))
        # The node never dies: its topics keep coming, and it answers at the end.
        self.assertLess(max_gap([w[0] for w in wheels if w[0] >= start]), 0.2, 'wheel_states gap')
        self.assertLess(max_gap([b[0] for b in bus if b[0] >= start]), 0.5, '/diagnostics gap')
        self.assertTrue(rosnode.rosnode_ping(NODE, max_count=1), 'the node does not answer')

        # --- events ----------------------------------------------------------------------
        cmds = [(t, m) for t, topic, m in items if topic == '/cmd_vel']
        events = []  # (bag time, kind, detail)
        last_valid = None
        for t, m in cmds:
            if not valid(m):
                continue
            moving = last_valid is not None and any(abs(x) > 1e-9 for x in (
                last_valid[1].linear.x, last_valid[1].linear.y, last_valid[1].angular.z))
            if last_valid is not None and t - last_valid[0] > TIMEOUT_S and moving:
                events.append((last_valid[0] + TIMEOUT_S, 'timeout', ''))
            zero = all(abs(x) < 1e-12 for x in (m.linear.x, m.linear.y, m.angular.z))
            if zero and moving:
                events.append((t, 'stop', ''))
            last_valid = (t, m)
        for t, topic, m in items:
            if topic == '/sim/inject_fault':
                events.append((t, 'fault', m.data))
        events.sort(key=lambda e: e[0])
        self.assertTrue(events, 'the bag has no events to check')

        checked = []
        for t_bag, kind, detail in events:
            t_ev = start + t_bag
            if kind in ('timeout', 'stop'):
                d, v0, bound = self.stop_distance(gt, t_ev, 1.0)
                mode = [m for m in modes if m[0] <= t_ev]
                checked.append('%s at %.2f s: v0 %.3f m/s, %.3f m (bound %.3f), mode before: %s' % (
                    kind, t_bag, v0, d, bound, mode[-1][1] if mode else '?'))
                self.assertLessEqual(d, bound, checked[-1])
                # The event must find the robot driving what the bag commanded before it.
                self.assertTrue(mode and mode[-1][1] == 'driving', checked[-1])
            elif fault_kind(detail) in FAULT_BOUNDS:
                f = fault_kind(detail)
                args = fault_args(detail)
                cause_s = args.get('duration', args.get('off', 0.2))
                to_error, to_recovery = FAULT_BOUNDS[f]
                wheel = int(args['wheel'])
                t_err = first(bus, lambda b: b[0] >= t_ev and b[1] == DiagnosticStatus.ERROR)
                self.assertIsNotNone(t_err, 'no CAN bus ERROR after ' + detail)
                self.assertLessEqual(t_err[0] - t_ev, (cause_s if f == 'restart' else 0.0) + to_error,
                                     'ERROR too late after %s: %s' % (detail, t_err[2]))
                self.assertIn('wheel %d' % wheel, t_err[2])
                t_ok = first(bus, lambda b: b[0] > t_err[0] and b[1] == DiagnosticStatus.OK)
                self.assertIsNotNone(t_ok, 'no recovery after ' + detail)
                recovery_bound = cause_s + to_recovery
                if f == 'restart' and self.recommissioning_periods:
                    # The node commissions the restarted drive again, one SDO transfer per period.
                    recovery_bound += self.recommissioning_periods / self.control_rate_hz
                line = '%s at %.2f s: ERROR after %.3f s ("%s")' % (detail, t_bag, t_err[0] - t_ev, t_err[2])
                if f == 'encoder':
                    # The drive's reaction, from its statusword: Fault reaction active first (the
                    # power stage braking), Fault once the ramp and the hold are over.
                    sw = lambda w: w[2][wheel - 1] & SW_STATE_MASK
                    faulted = first(wheels, lambda w: w[0] > t_ev and w[2][wheel - 1] & SW_FAULT)
                    self.assertIsNotNone(faulted, 'wheel %d never reported the fault' % wheel)
                    self.assertEqual(sw(faulted), SW_FAULT_REACTION_ACTIVE,
                                     'wheel %d statusword 0x%04x after %s: no quick-stop fault reaction '
                                     '(bridge opened at once?)' % (wheel, faulted[2][wheel - 1], detail))
                    # The ramp starts from the wheel's reference at the fault (the largest in the
                    # last 50 ms: the amplifier's interpolated target lags by <= one period).
                    rim0 = max(abs(w[1][wheel - 1]) for w in wheels if t_ev - 0.05 <= w[0] <= t_ev)
                    ramp_s = rim0 / self.a_min
                    # The first sample out of Fault reaction active. CiA 402 leaves it only for
                    # Fault; the master resets a drive in Fault within a period or two, so on a
                    # busy machine wheel_states (100 Hz) can miss that state and see the reset's
                    # Switch on disabled or later first — still out of the reaction, as the bridge.
                    in_fault = first(wheels, lambda w: w[0] > faulted[0] and sw(w) != SW_FAULT_REACTION_ACTIVE)
                    self.assertIsNotNone(in_fault, 'wheel %d never left Fault reaction active' % wheel)
                    self.assertIn(in_fault[2][wheel - 1] & 0x6F, AFTER_REACTION_STATES,
                                  'wheel %d statusword 0x%04x after Fault reaction active' % (wheel, in_fault[2][wheel - 1]))
                    reaction_s = in_fault[0] - t_ev
                    line += ', Fault reaction active for %.3f s (ramp %.3f s from %.3f m/s + hold %.3f s)' % (
                        reaction_s, ramp_s, rim0, self.hold_s)
                    # Not before the hold is over; not after ramp + hold + slack + one wheel_states
                    # period (10 ms) + the ROS latency (the injection's and wheel_states').
                    self.assertGreaterEqual(reaction_s, self.hold_s, line)
                    self.assertLessEqual(reaction_s, REACTION_SLACK_S + ramp_s + self.hold_s + 0.01 + ROS_LATENCY_S, line)
                    recovery_bound = encoder_recovery_bound(cause_s, ramp_s, self.hold_s)
                line += ', OK after %.3f s (bound %.3f)' % (t_ok[0] - t_ev, recovery_bound)
                self.assertLessEqual(t_ok[0] - t_ev, recovery_bound, 'recovery too late: ' + line)
                if cause_s >= 1.0:  # long enough to stop before the recovery
                    g0 = [g for g in gt if g[0] <= t_ev][-1]
                    v0 = g0[3]
                    d_core = braking_distance(g0[5], g0[6], g0[7])
                    line += ', v0 %.3f m/s' % v0
                    # The master was not operational before OK - one diagnostics period - latency.
                    t_recovered = t_ok[0] - DIAG_PERIOD_S - ROS_LATENCY_S
                    self.assertIsNotNone(first(wheels, lambda w: t_ev < w[0] <= t_recovered and
                                               max(abs(r) for r in w[1]) < 1e-9),
                                         'the references never went to zero after ' + detail)
                    if f in ('encoder', 'silence'):
                        # Every power stage stays on and brakes: the faulted wheel in its fault
                        # reaction (its ramp at a_min, or the master's braking target where that
                        # is nearer standstill), or (silence: its transceiver is dead, it still
                        # receives) on the master's references. So the robot itself stops within
                        # the core's distance (measured: encoder fault 0.82-0.84 x, heartbeat loss
                        # 0.98-1.05 x, from 0.5 m/s at 0.2 rad/s).
                        rest = first(gt, lambda g: g[0] > t_ev and g[3] < FAULT_REST_SPEED_MPS and
                                     g[4] < FAULT_REST_ANGULAR_RADPS)
                        self.assertIsNotNone(rest, 'the robot never came to rest after ' + detail)
                        d = math.hypot(rest[1] - g0[1], rest[2] - g0[2])
                        bound = d_core + STOP_MARGIN_M
                        # It stays there (no roll-on when the bridge opens after the hold) until
                        # the recovery.
                        still = [g for g in gt if rest[0] <= g[0] <= t_recovered]
                        self.assertTrue(still, line)
                        drift = max(math.hypot(g[1] - rest[1], g[2] - rest[2]) for g in still)
                        line += (', robot at rest after %.3f s and %.3f m = %.2f x the core\'s distance (bound %.3f), '
                                 'then within %.3f m of it until the recovery (max %.3f m/s)' % (
                                     rest[0] - t_ev, d, d / d_core, bound, drift, max(g[3] for g in still)))
                        self.assertLessEqual(d, bound, line)
                        self.assertLessEqual(drift, STOP_MARGIN_M, line)
                    else:
                        # Restart: the restarted wheel is unpowered (its amplifier lost power, so
                        # no fault reaction can brake it) and two wheels cannot brake the body's
                        # motion that rolls only that wheel (the simulator has no rolling
                        # resistance): "stopped" = every reference zero and the healthy wheels'
                        # rims at rest; the distance until then is bounded (docs/faults.md).
                        healthy = [i for i in range(3) if i != wheel - 1]
                        stopped = first(wheels, lambda w: w[0] > t_ev and max(abs(r) for r in w[1]) < 1e-9 and
                                        max(abs(w[3][i]) for i in healthy) < 0.02)
                        self.assertIsNotNone(stopped, 'the healthy wheels never stopped after ' + detail)
                        g1 = [g for g in gt if g[0] <= stopped[0]][-1]
                        d = math.hypot(g1[1] - g0[1], g1[2] - g0[2])
                        bound = FAULT_STOP_FACTOR * d_core + STOP_MARGIN_M
                        line += (', healthy wheels stopped after %.3f s and %.3f m = %.2f x the core\'s distance '
                                 '(bound %.3f), robot rolling on at %.3f m/s' % (
                                     stopped[0] - t_ev, d, d / d_core, bound, g1[3]))
                        self.assertLessEqual(d, bound, line)
                # cmd_vel kept coming: the robot drives again after the recovery.
                resumed = first(gt, lambda g: g[0] > t_ok[0] and g[3] > 0.3)
                self.assertIsNotNone(resumed, 'no resumption after ' + detail)
                self.assertLessEqual(resumed[0] - t_ok[0], 2.0)
                checked.append(line)
            else:  # a lossy / noisy bus: no stop
                args = fault_args(detail)
                window = [g for g in gt if t_ev + 0.3 <= g[0] <= t_ev + args['duration']]
                self.assertTrue(window)
                slowest = min(g[3] for g in window)
                checked.append('%s at %.2f s: slowest %.3f m/s' % (detail, t_bag, slowest))
                self.assertGreater(slowest, 0.4, checked[-1])
                self.assertFalse(any(b[1] == DiagnosticStatus.ERROR for b in bus
                                     if t_ev <= b[0] <= t_ev + args['duration']), 'ERROR on a noisy bus')
        faults_in_bag = sum(1 for e in events if e[1] == 'fault')
        self.assertEqual(len(applied), faults_in_bag, 'the simulator did not apply every injection')
        for line in checked:
            rospy.loginfo('bag %s: %s', os.path.basename(bag_path), line)
            print('bag %s: %s' % (os.path.basename(bag_path), line))
        print('bag %s: %s, max |reference| %.4f m/s, %.1f s' % (
            os.path.basename(bag_path), self.report, max_ref, end_of_bag - start))

    def stop_distance(self, gt, t_ev, factor):
        """Distance from the event to the first rest on ground truth, the speed at the
        event, and the bound factor x braking distance + margin."""
        before = [g for g in gt if g[0] <= t_ev]
        self.assertTrue(before, 'no ground truth before the event')
        g0 = before[-1]
        rest = first(gt, lambda g: g[0] > t_ev and g[3] < REST_SPEED_MPS and g[4] < REST_ANGULAR_RADPS)
        self.assertIsNotNone(rest, 'never at rest after the event at %.2f' % t_ev)
        return (math.hypot(rest[1] - g0[1], rest[2] - g0[2]), g0[3],
                factor * braking_distance(g0[5], g0[6], g0[7]) + STOP_MARGIN_M)


def encoder_recovery_bound(cause_s, ramp_s, hold_s):
    """Seconds from an encoder-fault injection to CAN bus OK. Resets are accepted once the
    drive is in Fault and the cause is gone: in Fault, the master's first reset goes out at
    once (none was sent during the reaction) and a refused one is retried every 0.2 s, so
    the later of (the cause's end + one retry) and (the reaction's end: ramp + hold + slack),
    then the enable sequence (6 periods), one diagnostics period and the ROS latency."""
    return (max(cause_s + 0.2, REACTION_SLACK_S + ramp_s + hold_s) +
            0.06 + DIAG_PERIOD_S + ROS_LATENCY_S)


def first(seq, pred):
    for x in seq:
        if pred(x):
            return x
    return None


def max_gap(times):
    return max((b - a for a, b in zip(times, times[1:])), default=float('inf'))


if __name__ == '__main__':
    rostest.rosrun('kiwi_controller', 'bag_replay', BagReplay)

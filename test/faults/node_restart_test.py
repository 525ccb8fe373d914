#!/usr/bin/python3
"""kiwi_controller_node restarting while the simulator runs, then a cmd_vel flood.

1. Start the node, drive at 0.5 m/s (cmd_vel at 50 Hz, kept up throughout, as a planner
   that does not know), SIGKILL the node: 100 ms after the last RPDO each amplifier's
   watchdog starts its fault reaction (firmware/src/kiwi_servo.c: "Fault reaction active",
   power stage on, its rim ramped to zero at a_min, standstill held for ceil(1000 top rim
   speed / a_min) + 100 ms, then the bridge opens: Fault). So the robot stops (ground
   truth) within 0.1 s x v0 + v0^2 / (2 a_min) + 3 cm, its wheels brake it (force > 1 N), and
   no drive force is left once the reaction is over (from 0.1 s + ramp + hold + 0.1 s after
   the kill, ramp <= v0 / a_min). Then restart the node: it finds every drive in Fault and
   resets it (its per-amplifier diagnostics count the resets), is operational within
   RESTART_BOUND_S of its start and drives again.
2. Flood: 20000 cmd_vel at 10 kHz (kiwi_test_cmd_vel_flood, bounded at 4 s) while the node
   runs at 100 Hz: the loop's cycle count over the flood gives its rate within 2 %, no
   deadline is skipped beyond those that kiwi_loop_floor (the same loop, fixed work, one per
   CPU) skips beside it in the same window (0 on a quiet platform), wheel_states keep coming,
   the robot drives the flooded command.
"""
import json
import math
import os
import signal
import subprocess
import tempfile
import threading
import time
import unittest

import yaml

import rospy
import rostest
from catkin.find_in_workspaces import find_in_workspaces
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from kiwi_controller.msg import WheelSlip, WheelStates
from nav_msgs.msg import Odometry

RATE_HZ = 100.0
RT_PRIORITY = 80             # the node's realtime_priority in node_restart.test
# Process start and parameter loading (~0.3 s measured), fault reset edge + enable sequence
# (<= 0.2 s + 5 SYNCs), one diagnostics period; 3 s leaves room for a loaded CI machine.
# No fault-reaction hold in it: the node is restarted only after every drive's reaction is
# over (the force check below needs that quiet stretch), so the drives are already in Fault
# and take the first reset edge. A node restarted during the hold would wait for the drives
# to reach Fault (the master sends no reset in Fault reaction active): up to ramp + hold more.
RESTART_BOUND_S = 3.0
WATCHDOG_S = 0.1             # the amplifiers' RPDO watchdog (docs/faults.md)
STOP_MARGIN_M = 0.03         # velocity-loop lag (~30 ms) + one control period at <= 1 m/s, as the gtests
REST_SPEED_MPS = 0.02        # "at rest" on ground truth after the reaction
QUIET_WINDOW_S = 0.3         # drive forces observed for this long after the reaction, node still dead
FORCE_N = 1.0                # a free wheel's spin-up J_w alpha / r; driving at 0.5 m/s takes tens of N
FLOOD_RATE_HZ, FLOOD_COUNT, FLOOD_MAX_S = 10000, 20000, 4.0
RATE_TOLERANCE = 0.02


def binary(name):
    return find_in_workspaces(['libexec'], 'kiwi_controller', name, first_matching_workspace_only=True)[0]


def simulated_robot():
    """a_min [m/s^2] (kiwi_design report: the core's smallest braking deceleration, the
    amplifiers' commissioned quick-stop ramp) and the top rim speed [m/s] of the robot the
    simulator runs (its ~robot parameters)."""
    robot = rospy.get_param('/kiwi_sim/robot')
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        yaml.safe_dump({'robot': robot}, f)
    try:
        report = json.loads(subprocess.check_output([binary('kiwi_design'), 'report', '--config', f.name]))
    finally:
        os.unlink(f.name)
    return report['accel_min'], float(robot['max_wheel_speed'])


class State:
    def __init__(self):
        self.lock = threading.Lock()
        self.bus = []    # (t, level, message)
        self.loop = []   # (t, values)
        self.gt = []     # (t, speed, vx, vy, x, y)
        self.wheels = []
        self.amps = {}    # name: (t, values), latest
        self.forces = []  # (t, max |drive force| [N])
        self.slips = []   # t of every sim/wheel_slip message with a wheel slipping
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diag, queue_size=100)
        rospy.Subscriber('sim/ground_truth', Odometry, self.on_gt, queue_size=100)
        rospy.Subscriber('kiwi_controller/wheel_states', WheelStates, self.on_wheels, queue_size=100)
        rospy.Subscriber('sim/wheel_slip', WheelSlip, self.on_slip, queue_size=100)

    def on_slip(self, m):
        with self.lock:
            t = time.monotonic()
            self.forces.append((t, max(abs(f) for f in m.drive_force_N)))
            if any(m.slipping):
                self.slips.append(t)

    def on_diag(self, m):
        t = time.monotonic()
        with self.lock:
            for s in m.status:
                if s.name.endswith('CAN bus'):
                    self.bus.append((t, s.level, s.message))
                elif s.name.endswith('control loop'):
                    self.loop.append((t, {kv.key: kv.value for kv in s.values}))
                elif 'amplifier (node' in s.name:
                    self.amps[s.name] = (t, {kv.key: kv.value for kv in s.values})

    def on_gt(self, m):
        with self.lock:
            self.gt.append((time.monotonic(), math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y),
                           m.twist.twist.linear.x, m.twist.twist.linear.y,
                           m.pose.pose.position.x, m.pose.pose.position.y))

    def on_wheels(self, m):
        with self.lock:
            self.wheels.append(time.monotonic())


def wait_for(cond, timeout_s, what):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.005)  # polling a condition that the subscriber threads update
    raise AssertionError('timed out after %.1f s waiting for %s' % (timeout_s, what))


class NodeRestart(unittest.TestCase):
    def setUp(self):
        rospy.init_node('node_restart_test', anonymous=True)
        self.state = State()
        self.pub = rospy.Publisher('cmd_vel', Twist, queue_size=10)
        self.cmd = Twist()
        self.publishing = True
        self.thread = threading.Thread(target=self.teleop, daemon=True)
        self.thread.start()

    def teleop(self):
        rate = rospy.Rate(50)
        while not rospy.is_shutdown() and self.publishing:
            self.pub.publish(self.cmd)
            rate.sleep()

    def start_node(self):
        return subprocess.Popen([binary('kiwi_controller_node'), '__name:=kiwi_controller'])

    def first_bus(self, after, level):
        with self.state.lock:
            for b in self.state.bus:
                if b[0] > after and b[1] == level:
                    return b
        return None

    def speed(self):
        with self.state.lock:
            return self.state.gt[-1][1] if self.state.gt else 0.0

    def test_restart_then_flood(self):
        s = self.state
        node = self.start_node()
        try:
            t0 = time.monotonic()
            wait_for(lambda: self.first_bus(t0, DiagnosticStatus.OK), 10.0, 'first start operational')
            self.cmd.linear.x = 0.5
            wait_for(lambda: self.speed() > 0.49, 5.0, 'driving at 0.5 m/s (steady)')
            # --- crash --------------------------------------------------------------
            a_min, top_rim_mps = simulated_robot()
            # The simulator commissions the reaction (SimulatedRobot::amplifierConfigFor): ramp at
            # a_min at the rim, hold ceil(1000 top rim speed / a_min) + 100 ms.
            hold_s = (math.ceil(1000.0 * top_rim_mps / a_min) + 100.0) / 1000.0
            node.send_signal(signal.SIGKILL)
            node.wait()
            t_kill = time.monotonic()
            with s.lock:
                g0 = s.gt[-1]
            v_kill = g0[1]
            # Translating (omega = 0): every rim speed is at most |v|, so each ramp <= v0 / a_min.
            ramp_s = v_kill / a_min
            reaction_end = t_kill + WATCHDOG_S + ramp_s + hold_s  # every bridge open by then
            t_quiet = reaction_end + 0.1
            # The robot stops: the last references for the watchdog's 100 ms, then every wheel's ramp.
            def rest():
                with s.lock:
                    return next((g for g in s.gt if g[0] > t_kill and g[1] < REST_SPEED_MPS), None)
            g1 = wait_for(rest, WATCHDOG_S + ramp_s + 2.0, 'the robot at rest after the kill')
            d = math.hypot(g1[4] - g0[4], g1[5] - g0[5])
            bound = WATCHDOG_S * v_kill + v_kill ** 2 / (2.0 * a_min) + STOP_MARGIN_M
            print('crash: at %.3f m/s; at rest after %.3f s and %.3f m (bound %.3f = %.1f s x v0 + braking '
                  'distance %.3f m + %.2f m)' % (v_kill, g1[0] - t_kill, d, bound, WATCHDOG_S,
                                                 v_kill ** 2 / (2.0 * a_min), STOP_MARGIN_M))
            self.assertLessEqual(d, bound, 'stop distance after the kill')
            # The node stays dead until the reaction is over and for QUIET_WINDOW_S more.
            def quiet_window_seen():
                with s.lock:
                    return bool(s.forces) and s.forces[-1][0] >= t_quiet + QUIET_WINDOW_S
            wait_for(quiet_window_seen, t_quiet + QUIET_WINDOW_S - time.monotonic() + 2.0,
                     'wheel forces until %.1f s after the kill' % (t_quiet + QUIET_WINDOW_S - t_kill))
            with s.lock:
                braking = [f[1] for f in s.forces if t_kill + WATCHDOG_S <= f[0] <= t_kill + WATCHDOG_S + ramp_s]
                quiet = [f[1] for f in s.forces if t_quiet <= f[0]]
                pushing = [f[0] for f in s.forces if f[0] > t_kill and f[1] > FORCE_N]
                after_rest = [g for g in s.gt if g1[0] <= g[0]]
                slipped = [t for t in s.slips if t_kill <= t <= t_quiet + QUIET_WINDOW_S]
            self.assertTrue(braking and quiet, 'no wheel forces while the node was dead')
            # The amplifiers' own stop (each ramps its rim at a_min) never slips a wheel.
            self.assertEqual(slipped, [], 'a wheel slipped during the fault reaction, %.3f s after the kill'
                             % ((slipped[0] - t_kill) if slipped else 0.0))
            drift = max(math.hypot(g[4] - g1[4], g[5] - g1[5]) for g in after_rest)
            print('crash: reaction ramp <= %.3f s + hold %.3f s; max |drive force| %.3f N while ramping, %.3f N '
                  'from %.3f s after the kill; last force > %.1f N %.3f s after the kill; robot within %.4f m of '
                  'its rest point since, max %.3f m/s' % (
                      ramp_s, hold_s, max(braking), max(quiet), t_quiet - t_kill, FORCE_N,
                      (pushing[-1] - t_kill) if pushing else float('nan'), drift, max(g[1] for g in after_rest)))
            # The drives brake (power stages on during the ramp) ...
            self.assertGreater(max(braking), FORCE_N, 'no wheel brakes after the kill')
            # ... and once every bridge is open nothing pushes (|drive force| below 1 N).
            self.assertLess(max(quiet), FORCE_N, 'a wheel still driven after the fault reaction')
            # It stays at rest when the bridges open (nothing rolls it on).
            self.assertLessEqual(drift, STOP_MARGIN_M, 'the robot moved after it had stopped')
            # --- restart ------------------------------------------------------------
            t_start = time.monotonic()
            node = self.start_node()
            ok = wait_for(lambda: self.first_bus(t_start, DiagnosticStatus.OK), RESTART_BOUND_S + 2.0,
                          'operational after the restart')
            # The watchdog had put every drive in Fault: the new master reset each (its first
            # reset edge goes out in its first cycle and is accepted, the cause being gone).
            with s.lock:
                resets = {n: int(v[1]['fault resets sent']) for n, v in s.amps.items() if v[0] >= ok[0]}
            self.assertEqual(len(resets), 3, resets)
            self.assertTrue(all(r >= 1 for r in resets.values()), 'a drive was not in Fault: %s' % resets)
            print('restart: operational after %.3f s (bound %.1f), fault resets %s' % (
                ok[0] - t_start, RESTART_BOUND_S, sorted(resets.values())))
            self.assertLessEqual(ok[0] - t_start, RESTART_BOUND_S)
            # The robot is at rest; the restarted node takes up the 0.5 m/s along x still being
            # published, then a new command (0.4 m/s along y) shows it driving: x braked away, y reached.
            self.cmd = Twist()
            self.cmd.linear.y = 0.4
            t_cmd = time.monotonic()

            def sideways():
                with s.lock:
                    g = s.gt[-1]
                return abs(g[2]) < 0.02 and abs(g[3] - 0.4) < 0.02 and time.monotonic()
            t_drive = wait_for(sideways, 5.0, 'the restarted node driving 0.4 m/s along y')
            print('restart: 0.4 m/s along y reached (x braked) %.3f s after the new command' % (t_drive - t_cmd))

            # --- flood ----------------------------------------------------------------
            self.publishing = False
            self.thread.join()
            with s.lock:
                loop_before = s.loop[-1]
            # The platform's floor beside it, in the same window: the node's own loop with fixed
            # work (kiwi_loop_floor) at the node's scheduling (SCHED_FIFO 80, 100 us busy
            # wait, 100 Hz: node_restart.test), one per CPU pinned there. A kernel stall of this VM (0.3-20 ms)
            # skips a 10 ms deadline of any loop on the stalled CPU: the node may skip only
            # as many as the floor loops do.
            floors = [subprocess.Popen(['taskset', '-c', str(cpu), binary('kiwi_loop_floor'), '%.0f' % RATE_HZ,
                                        '%.0f' % (FLOOD_MAX_S + 1.0), str(RT_PRIORITY), '100', '15'],
                                       stdout=subprocess.PIPE, universal_newlines=True)
                      for cpu in sorted(os.sched_getaffinity(0))]
            flood = subprocess.run([binary('kiwi_test_cmd_vel_flood'), str(FLOOD_RATE_HZ), str(FLOOD_COUNT),
                                    str(FLOOD_MAX_S), '0.3', '0.0', '0.0'],
                                   stdout=subprocess.PIPE, universal_newlines=True, timeout=30)
            self.assertEqual(flood.returncode, 0)
            t_flood_end = time.monotonic()
            speed_after_flood = self.speed()  # before waiting for the floor loops (the cmd_vel timeout is 0.5 s)
            words = flood.stdout.split()  # published N in T s (R Hz)
            sent, seconds = int(words[1]), float(words[3])
            self.assertEqual(sent, FLOOD_COUNT, flood.stdout)
            self.assertGreater(sent / seconds, 0.8 * FLOOD_RATE_HZ, 'the flood was not a flood: ' + flood.stdout)
            with s.lock:
                loop_after = [l for l in s.loop if l[0] <= t_flood_end][-1]
                wheel_times = [w for w in s.wheels if loop_before[0] <= w <= t_flood_end]
            floor_skipped, floor_max_us = 0, 0
            for f in floors:
                out, _ = f.communicate(timeout=FLOOD_MAX_S + 10.0)
                self.assertEqual(f.returncode, 0, 'kiwi_loop_floor failed: %r' % out)
                floor = json.loads(out)
                floor_skipped += int(floor['skipped'])
                floor_max_us = max(floor_max_us, int(floor['lateness_max_us']))
            cycles = int(loop_after[1]['cycles']) - int(loop_before[1]['cycles'])
            dt = loop_after[0] - loop_before[0]
            rate = cycles / dt
            overruns = int(loop_after[1]['overruns (deadlines skipped)']) - int(loop_before[1]['overruns (deadlines skipped)'])
            print('flood: %s; loop %d cycles in %.3f s = %.2f Hz (target %.0f), %d deadlines skipped '
                  '(the floor loops beside it: %d, their max lateness %d us), lateness p50/p99/max %s us' % (
                      flood.stdout.strip(), cycles, dt, rate, RATE_HZ, overruns, floor_skipped, floor_max_us,
                      loop_after[1]['lateness p50/p99/max [us]']))
            # The diagnostics' timestamps are their receipt here (±10 ms each end): over >= 2 s
            # that is within 1 %, so a 2 % bound on the rate measures the loop, not the probe.
            self.assertGreater(dt, 1.9)
            self.assertLessEqual(abs(rate - RATE_HZ) / RATE_HZ, RATE_TOLERANCE)
            self.assertLessEqual(overruns, floor_skipped, 'deadlines skipped beyond the platform floor')
            self.assertLess(max(b - a for a, b in zip(wheel_times, wheel_times[1:])), 0.1, 'wheel_states gap')
            self.assertGreater(speed_after_flood, 0.25, 'not driving the flooded command')
            self.assertIsNone(node.poll(), 'the node died')
        finally:
            if node.poll() is None:
                node.send_signal(signal.SIGINT)
                self.assertEqual(node.wait(timeout=10), 0, 'the node did not shut down cleanly')


if __name__ == '__main__':
    rostest.rosrun('kiwi_controller', 'node_restart', NodeRestart)

#!/usr/bin/python3
"""Writes the recorded-bag scenarios of test/bags/ (docs/faults.md, "Recorded bags").

Each bag holds only the inputs of a run: geometry_msgs/Twist on /cmd_vel at 50 Hz (a
joystick teleop's rate) and std_msgs/String fault commands on /sim/inject_fault
(include/kiwi_controller/sim/fault_injection.hpp). What the node and the simulator do with
them is checked live by test/faults/bag_replay_test.py, so a bag never goes stale when the
controller changes. The messages are generated from the scenario below with a fixed seed
and exact stamps (recording a live publisher would only add scheduler jitter), so a rerun
gives byte-identical bags. Usage: scripts/record_bags.sh (or this file with OUT_DIR).
"""
import math
import random
import sys

import rosbag
import rospy
from geometry_msgs.msg import Twist
from std_msgs.msg import String

CMD_PERIOD_S = 0.02   # 50 Hz
T0 = 1000.0           # bag start [s]; playback uses times relative to the first message


class Scenario:
    def __init__(self):
        self.t = 0.0
        self.messages = []  # (t, topic, msg)

    def twist(self, vx, vy, wz):
        m = Twist()
        m.linear.x, m.linear.y, m.angular.z = vx, vy, wz
        self.messages.append((self.t, '/cmd_vel', m))

    def hold(self, seconds, fn):
        """Publishes fn(tau) every 20 ms for `seconds` (tau = time into this segment)."""
        n = int(round(seconds / CMD_PERIOD_S))
        for k in range(n):
            self.twist(*fn(k * CMD_PERIOD_S))
            self.t += CMD_PERIOD_S

    def silence(self, seconds):
        self.t += seconds

    def fault(self, text):
        self.messages.append((self.t, '/sim/inject_fault', String(data=text)))

    def write(self, path):
        with rosbag.Bag(path, 'w') as bag:
            for t, topic, msg in self.messages:
                bag.write(topic, msg, rospy.Time.from_sec(T0 + t))


def drive():
    """Teleop-like driving, steps and reversals in 8 directions and in rotation, spinning
    while translating, a commanded stop. Everything here the limiter can honour."""
    s = Scenario()
    rng = random.Random(7)
    # Teleop: a joystick filtered like a hand, 8 s, up to ~0.6 m/s and 1 rad/s.
    state = [0.0, 0.0, 0.0]
    target = [0.0, 0.0, 0.0]

    def teleop(tau):
        if int(tau / 0.8) != int((tau - CMD_PERIOD_S) / 0.8) or tau == 0.0:
            target[:] = [rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-1.0, 1.0)]
        for i in range(3):
            state[i] += 0.15 * (target[i] - state[i])
        return tuple(state)
    s.hold(8.0, teleop)
    # Steps and reversals: 0.8 m/s along each of 8 directions, then its opposite at once.
    for k in range(8):
        a = k * math.pi / 4
        s.hold(0.7, lambda tau, a=a: (0.8 * math.cos(a), 0.8 * math.sin(a), 0.0))
        s.hold(0.7, lambda tau, a=a: (-0.8 * math.cos(a), -0.8 * math.sin(a), 0.0))
    s.hold(0.7, lambda tau: (0.0, 0.0, 2.5))   # rotation step and reversal
    s.hold(0.7, lambda tau: (0.0, 0.0, -2.5))
    # Spinning while translating.
    s.hold(2.5, lambda tau: (0.5, 0.0, 1.5))
    s.hold(2.0, lambda tau: (0.0, -0.4, -2.0))
    s.hold(1.5, lambda tau: (0.6, 0.3, 0.8))
    # Commanded stop: zero published for 2 s.
    s.hold(2.0, lambda tau: (0.0, 0.0, 0.0))
    return s


def bad_input():
    """NaN, Inf and absurd commands in bursts between good ones; a burst longer than the
    timeout (no valid command → timeout stop); a cmd_vel dropout (timeout stop)."""
    s = Scenario()
    nan, inf = float('nan'), float('inf')
    good = lambda tau: (0.5, 0.1, 0.3)
    s.hold(2.5, good)
    bursts = [
        (nan, 0.0, 0.0), (0.0, nan, 0.0), (0.0, 0.0, nan), (inf, 0.0, 0.0), (0.0, -inf, 0.0),
        (0.0, 0.0, inf), (50.0, 0.0, 0.0), (0.0, -1e300, 0.0), (0.0, 0.0, 100.0), (12.0, 12.0, 0.0),
    ]
    # Short bursts (0.3 s < the 0.5 s timeout): the last good command holds.
    for k in range(0, len(bursts), 2):
        s.hold(0.3, lambda tau, k=k: bursts[k] if int(tau / CMD_PERIOD_S) % 2 == 0 else bursts[k + 1])
        s.hold(0.6, good)
    # A 1.5 s burst of nothing but bad commands: no valid command → timeout stop.
    s.hold(1.5, lambda tau: bursts[int(tau / CMD_PERIOD_S) % len(bursts)])
    s.hold(2.5, lambda tau: (-0.4, 0.3, -0.5))
    # Dropout: the publisher dies for 2.5 s (timeout stop), then comes back.
    s.silence(2.5)
    s.hold(1.5, good)
    s.hold(1.5, lambda tau: (0.0, 0.0, 0.0))
    return s


def servo_fault():
    """Driving while amplifiers fault mid-run; cmd_vel keeps coming (the planner does not
    know), so each recovery resumes on the next (fresh) command."""
    s = Scenario()
    cruise = lambda tau: (0.5, 0.0, 0.2)
    s.hold(3.0, cruise)
    s.fault('encoder wheel=2 duration=1.5')      # EMCY 0x7305, resets refused for 1.5 s
    s.hold(4.0, cruise)
    s.fault('silence wheel=1 duration=1.5')      # no heartbeat / TPDO from wheel 1
    s.hold(4.0, cruise)
    s.fault('restart wheel=3 off=1.2')           # power loss, boot-up after 1.2 s
    s.hold(4.0, cruise)
    s.fault('overcurrent wheel=1 duration=0.05')  # EMCY 0x2310, then immediate recovery
    s.hold(2.5, cruise)
    # A noisy, lossy bus: must not stop the robot.
    s.fault('drop probability=0.05 duration=3')
    s.fault('duplicate probability=0.3 duration=3')
    s.fault('garbage rate=500 duration=3')
    s.hold(3.5, cruise)
    s.hold(2.0, lambda tau: (0.0, 0.0, 0.0))
    return s


if __name__ == '__main__':
    out = sys.argv[1] if len(sys.argv) > 1 else '.'
    for name, make in (('drive', drive), ('bad_input', bad_input), ('servo_fault', servo_fault)):
        scenario = make()
        path = '%s/%s.bag' % (out, name)
        scenario.write(path)
        print('%s: %d messages, %.1f s' % (path, len(scenario.messages), scenario.t))

#!/usr/bin/env python3
"""The installed simulated_robot.launch drives (scripts/install_test.sh runs this against it).

Waits for the controller's odom and limits, commands 0.3 m/s forward for 3 s and checks:
  - limits: the velocity space has its half-spaces, the request is the command and the
    limited twist equals it (a feasible command is passed unchanged);
  - driving: every amplifier reports CiA 402 "operation enabled" (statusword & 0x6F = 0x27);
  - odom moved forward by the commanded distance less the ramp (> 0.6 m of 0.9 m), not
    sideways (< 5 cm), and agrees with sim/ground_truth to 2 cm.
Prints one line per check; exit status 0 when all hold, 1 otherwise.
"""
import math
import sys
import threading

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

from kiwi_controller.msg import Limits, WheelStates

SPEED_MPS = 0.3
DRIVE_S = 3.0
OPERATION_ENABLED = 0x27  # CiA 402 statusword bits 0x6F


class Latest:
    """The last message of each topic, under one lock."""

    def __init__(self):
        self.lock = threading.Lock()
        self.msgs = {}

    def store(self, name):
        def callback(msg):
            with self.lock:
                self.msgs[name] = msg
        return callback

    def get(self, name):
        with self.lock:
            return self.msgs.get(name)


def wait_for(latest, names, timeout_s):
    deadline = rospy.get_time() + timeout_s
    while not rospy.is_shutdown() and rospy.get_time() < deadline:
        if all(latest.get(n) is not None for n in names):
            return True
        rospy.sleep(0.1)
    return False


def position(odom):
    p = odom.pose.pose.position
    return p.x, p.y


def main():
    rospy.init_node("install_sim_drive_check")
    latest = Latest()
    subs = [rospy.Subscriber("/odom", Odometry, latest.store("odom")),
            rospy.Subscriber("/sim/ground_truth", Odometry, latest.store("truth")),
            rospy.Subscriber("/kiwi_controller/limits", Limits, latest.store("limits")),
            rospy.Subscriber("/kiwi_controller/wheel_states", WheelStates, latest.store("wheels"))]
    cmd_pub = rospy.Publisher("/cmd_vel", Twist, queue_size=1)
    failures = []

    def check(ok, line):
        print(("ok: " if ok else "FAILED: ") + line, flush=True)
        if not ok:
            failures.append(line)

    topics = ["odom", "truth", "limits", "wheels"]
    if not wait_for(latest, topics, 30.0):
        missing = [n for n in topics if latest.get(n) is None]
        print("FAILED: no message within 30 s on " + ", ".join(missing), flush=True)
        return 1
    odom0, truth0 = position(latest.get("odom")), position(latest.get("truth"))

    cmd = Twist()
    cmd.linear.x = SPEED_MPS
    rate = rospy.Rate(20)
    statuswords_seen = set()
    end = rospy.get_time() + DRIVE_S
    while not rospy.is_shutdown() and rospy.get_time() < end:
        cmd_pub.publish(cmd)
        rate.sleep()
        wheels = latest.get("wheels")
        statuswords_seen.add(tuple(s & 0x6F for s in wheels.statusword))
    limits, wheels = latest.get("limits"), latest.get("wheels")
    odom1, truth1 = position(latest.get("odom")), position(latest.get("truth"))
    cmd_pub.publish(Twist())

    check(len(limits.velocity_space) >= 6,
          "limits: %d half-spaces in the velocity space (>= 6)" % len(limits.velocity_space))
    requested, limited = limits.requested_twist, limits.limited_twist
    check(abs(requested.x - SPEED_MPS) < 1e-9 and abs(requested.y) < 1e-9 and abs(requested.z) < 1e-9,
          "limits: requested (%.3f, %.3f, %.3f) = the command (%.1f, 0, 0)"
          % (requested.x, requested.y, requested.z, SPEED_MPS))
    check(abs(limited.x - SPEED_MPS) < 1e-6 and abs(limited.y) < 1e-6 and abs(limited.z) < 1e-6,
          "limits: limited (%.3f, %.3f, %.3f) = the feasible command" % (limited.x, limited.y, limited.z))
    enabled = [s & 0x6F == OPERATION_ENABLED for s in wheels.statusword]
    check(len(enabled) == 3 and all(enabled),
          "driving: statuswords %s, operation enabled on all three (seen while driving: %s)"
          % (["0x%04X" % s for s in wheels.statusword],
             sorted(tuple("0x%02X" % s for s in seen) for seen in statuswords_seen)))
    dx, dy = odom1[0] - odom0[0], odom1[1] - odom0[1]
    check(dx > 0.6 and abs(dy) < 0.05,
          "odom: moved %.3f m forward (> 0.6 m of %.1f m commanded), %.3f m sideways (< 0.05 m)"
          % (dx, SPEED_MPS * DRIVE_S, dy))
    truth_dx, truth_dy = truth1[0] - truth0[0], truth1[1] - truth0[1]
    error = math.hypot(dx - truth_dx, dy - truth_dy)
    check(error < 0.02, "odom vs sim/ground_truth: %.4f m apart after %.3f m (< 0.02 m)"
          % (error, math.hypot(truth_dx, truth_dy)))
    for sub in subs:
        sub.unregister()
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

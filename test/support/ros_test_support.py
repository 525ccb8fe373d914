"""What the Python rostests share: waiting on a condition, the amplifiers' diagnostics, a
reserve along a direction of a Limits message's half-spaces.

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', 'support'))
    from ros_test_support import wait_for, amplifier_statuses
"""
import math
import time

import rospy


def wait_for(condition, timeout_s, poll_s=0.01):
    """Polls condition() (set by subscriber threads) until it is true or timeout_s of wall time
    pass; returns its last value. No fixed sleeps in the tests: they wait on what they check."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not rospy.is_shutdown():
        value = condition()
        if value:
            return value
        time.sleep(poll_s)
    return condition()


def amplifier_statuses(diagnostics):
    """(status name, node id, {key: value}) of each "wheel N amplifier (node M)" status in a
    diagnostic_msgs/DiagnosticArray (docs/node.md, /diagnostics)."""
    for s in diagnostics.status:
        if ' amplifier (node ' in s.name:
            node = int(s.name.split('(node ')[1].rstrip(')'))
            yield s.name, node, dict((kv.key, kv.value) for kv in s.values)


def friction_status(diagnostics):
    """(level, message, {key: value}) of the node's "friction" status in a
    diagnostic_msgs/DiagnosticArray, or None when the array has none (docs/node.md)."""
    for s in diagnostics.status:
        if s.name.endswith(': friction'):
            return s.level, s.message, dict((kv.key, kv.value) for kv in s.values)
    return None


def ray_reserve(halfspaces, d):
    """Largest t with t·d inside kiwi_controller/HalfSpace rows n·x <= b (the core's castRay)."""
    t = math.inf
    for h in halfspaces:
        nd = sum(h.normal[i] * d[i] for i in range(3))
        if nd > 1e-12:
            t = min(t, h.offset / nd)
    return t

#!/usr/bin/env python3
"""A screenshot of the navigation demo in rviz (config/demo.rviz), for README and docs/images.

Starts its own Xvfb (1600x1000, the size of demo.rviz's window) and ROS master (a free port;
a CAN bus port of its own), then `roslaunch kiwi_controller navigation_demo.launch rviz:=true`
and waits until the robot has driven DRIVE_S seconds of the goal sequence (wall time from
its first motion on sim/ground_truth), then until rviz has drawn the phase spaces (it
subscribes to kiwi_controller/phase_space and the controller reports building them), and
grabs the screen with ImageMagick's `import`. Prints which of the topics demo.rviz shows
have a publisher (a missing one is missing from the picture), the distance driven and the
planner's status. Exit 1 when the demo did not start, the robot did not move, or rviz
drew nothing.

Usage: demo_rviz_screenshot.py --screenshot PNG [--drive-s 25] [--planner dwa|nd]
       [--launch-arg NAME:=VALUE ...]   (workspace sourced; /usr/bin/python3)
scripts/make_images.sh runs it for docs/images/navigation_demo_rviz.png.
"""
import argparse
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rviz_markers_test import free_port, require_program, saturated_pixels, start_xvfb  # noqa: E402

SCREEN = "1600x1000x24"
# What config/demo.rviz shows, by topic.
SHOWN_TOPICS = ["/map", "/scan", "/world/obstacles", "/kiwi_planner/global_path", "/kiwi_planner/path",
                "/kiwi_planner/goal", "/kiwi_planner/obstacle_memory", "/kiwi_controller/phase_space",
                "/sim/ground_truth_path", "/robot_description"]
START_TIMEOUT_S = 60.0


class Failure(Exception):
    pass


def wait(condition, timeout_s, what):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.1)
    raise Failure("timed out after %.0f s waiting for %s" % (timeout_s, what))


def run(args, work, log, processes):
    for program in ("rviz", "import", "roslaunch", "Xvfb"):
        require_program(program)
    xvfb, display = start_xvfb(log, SCREEN)
    processes.append(xvfb)
    port = free_port()
    env = dict(os.environ, DISPLAY=display, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_HOSTNAME="127.0.0.1",
               ROS_LOG_DIR=os.path.join(work, "ros_log"))
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_HOSTNAME", "ROS_LOG_DIR")})
    bus = "udp://239.255.0.1:%d" % random.randint(33000, 33999)
    command = ["roslaunch", "-p", str(port), "kiwi_controller", "navigation_demo.launch", "rviz:=true",
               "planner:=" + args.planner, "can_interface:=" + bus, "exit_after_summary:=false"] + args.launch_arg
    print("running: %s" % " ".join(command))
    processes.append(subprocess.Popen(command, env=env, stdout=log, stderr=log, start_new_session=True))
    import rosgraph
    master = rosgraph.Master("/kiwi_demo_rviz_screenshot")
    wait(master.is_online, START_TIMEOUT_S, "the ROS master")

    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String
    rospy.init_node("kiwi_demo_rviz_screenshot", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    state = {"start": None, "first": None, "last": None, "distance": 0.0, "status": "", "built": 0.0}

    def on_gt(msg):
        p = msg.pose.pose.position
        with lock:
            if state["first"] is None:
                state["first"] = p
            if state["last"] is not None:
                state["distance"] += math.hypot(p.x - state["last"].x, p.y - state["last"].y)
            state["last"] = p
            if state["start"] is None and math.hypot(p.x - state["first"].x, p.y - state["first"].y) > 0.02:
                state["start"] = time.time()

    def on_status(msg):
        with lock:
            state["status"] = msg.data

    def on_diag(msg):
        for status in msg.status:
            for kv in status.values:
                if kv.key == "phase-space messages published":
                    with lock:
                        state["built"] = float(kv.value)

    subs = [rospy.Subscriber("/sim/ground_truth", Odometry, on_gt),
            rospy.Subscriber("/kiwi_planner/status", String, on_status),
            rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag)]

    def moving():
        with lock:
            return state["start"] is not None
    wait(moving, START_TIMEOUT_S, "the robot to start (sim/ground_truth)")
    print("robot moving; waiting %.0f s of the goal sequence" % args.drive_s)

    def rviz_subscribes():
        _, subscribers, _ = master.getSystemState()
        return "/rviz" in dict((t, n) for t, n in subscribers).get("/kiwi_controller/phase_space", [])
    wait(rviz_subscribes, START_TIMEOUT_S, "/rviz to subscribe to /kiwi_controller/phase_space")
    with lock:
        start = state["start"]
    # Drive; rviz draws markers ~1.5 s after they arrive, so the picture lags a little.
    while time.time() < start + args.drive_s:
        time.sleep(0.2)
    with lock:
        built = state["built"]
    if built <= 0:
        raise Failure("the controller reports no phase-space messages built for rviz")

    publishers, _, _ = master.getSystemState()
    published = dict(publishers)
    params = set(master.getParamNames())
    for topic in SHOWN_TOPICS:
        present = topic in params if topic == "/robot_description" else bool(published.get(topic))
        print("  %-32s %s" % (topic, "published" if present else "MISSING (not in the picture)"))

    shot = os.path.join(work, "screenshot.png")
    subprocess.run(["import", "-display", display, "-window", "root", shot], check=True, stdout=log, stderr=log)
    count = saturated_pixels(shot)
    with lock:
        print("after %.1f s: %.2f m driven, status \"%s\", %d saturated pixels"
              % (time.time() - start, state["distance"], state["status"], count))
    shutil.copyfile(shot, args.screenshot)
    for s in subs:
        s.unregister()
    if count < 20000:
        raise Failure("only %d saturated pixels: rviz drew little" % count)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--screenshot", required=True, help="PNG to write")
    parser.add_argument("--drive-s", type=float, default=25.0, help="seconds of driving before the picture")
    parser.add_argument("--planner", default="dwa", choices=["dwa", "nd"])
    parser.add_argument("--launch-arg", action="append", default=[], help="extra NAME:=VALUE for the launch")
    args = parser.parse_args()
    work = tempfile.mkdtemp(prefix="kiwi_demo_rviz_")
    log = open(os.path.join(work, "processes.log"), "w")
    processes = []
    try:
        run(args, work, log, processes)
        return 0
    except Failure as error:
        print("demo_rviz_screenshot: %s (logs in %s)" % (error, work), file=sys.stderr)
        return 1
    finally:
        for process in reversed(processes[1:]):
            if process.poll() is None:
                try:
                    os.killpg(process.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        for process in reversed(processes[1:]):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
        if processes:
            processes[0].terminate()
            processes[0].wait(timeout=10)
        log.close()


if __name__ == "__main__":
    sys.exit(main())

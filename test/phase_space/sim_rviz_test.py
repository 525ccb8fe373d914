#!/usr/bin/env python3
"""`roslaunch kiwi_controller simulated_robot.launch rviz:=true` shows the live stack: a script-driven test
that writes JUnit XML.

Starts its own Xvfb and ROS master (free display and port; a test-specific CAN bus port), then
simulated_robot.launch with rviz:=true (kiwi_sim, kiwi_controller_node, robot_state_publisher, rviz with
config/kiwi.rviz as /rviz) and drives the robot on a wide arc with cmd_vel (0.3, 0.1 m/s, 0.05 rad/s).
Checks:
  1. subscriber: /rviz subscribes to /kiwi_controller/phase_space, and the node reports (its
     /diagnostics counter) that it builds the markers for it — nobody else subscribes;
  2. moving: sim/ground_truth has moved more than 1 m (an arc the odometry displays show)
     and odom agrees to 2 cm;
  3. wheel_frames: robot_state_publisher broadcasts base_link -> wheel_1..3 (RobotModel's TF);
  4. namespaces: rviz's saved config lists all nine marker namespaces;
  5. screenshot: far more saturated pixels than the splash screen alone (~2.4k).
Missing programs are failures, not skips.

Usage: sim_rviz_test.py --junit FILE [--screenshot PNG]   (workspace sourced; /usr/bin/python3)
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
from rviz_markers_test import (EXPECTED_NAMESPACES, MIN_SATURATED_PIXELS, SPLASH_SATURATED_PIXELS, Failure,  # noqa: E402
                               free_port, require_program, saturated_pixels, start_xvfb)
import rviz_markers_test  # noqa: E402

TOPIC = "/kiwi_controller/phase_space"
TIMEOUT_S = 40.0


def wait(condition, timeout_s, what):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.05)
    raise Failure("timed out after %.0f s waiting for %s" % (timeout_s, what))


def run(args, results):
    import yaml
    work = tempfile.mkdtemp(prefix="kiwi_sim_rviz_test_")
    log = open(os.path.join(work, "processes.log"), "w")
    processes = []
    try:
        for program in ("rviz", "import", "roslaunch", "Xvfb"):
            require_program(program)
        xvfb, display = start_xvfb(log)
        processes.append(xvfb)
        port = free_port()
        env = dict(os.environ, DISPLAY=display, ROS_MASTER_URI="http://127.0.0.1:%d" % port,
                   ROS_HOSTNAME="127.0.0.1", ROS_LOG_DIR=os.path.join(work, "ros_log"))
        os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_HOSTNAME", "ROS_LOG_DIR")})
        bus = "udp://239.255.0.1:%d" % random.randint(32000, 32999)
        processes.append(subprocess.Popen(["roslaunch", "-p", str(port), "kiwi_controller", "simulated_robot.launch", "rviz:=true",
                                           "can_interface:=" + bus], env=env, stdout=log, stderr=log,
                                          start_new_session=True))
        import rosgraph
        master = rosgraph.Master("/kiwi_sim_rviz_test")
        wait(master.is_online, TIMEOUT_S, "the ROS master")

        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from tf2_msgs.msg import TFMessage
        rospy.init_node("kiwi_sim_rviz_test", anonymous=True, disable_signals=True)
        state = {"built": 0, "gt": None, "gt0": None, "odom": None, "frames": set()}
        lock = threading.Lock()

        def on_diag(msg):
            for status in msg.status:
                for kv in status.values:
                    if kv.key == "phase-space messages published":
                        with lock:
                            state["built"] = float(kv.value)

        def on_gt(msg):
            with lock:
                state["gt"] = msg.pose.pose.position
                if state["gt0"] is None:
                    state["gt0"] = msg.pose.pose.position

        def on_odom(msg):
            with lock:
                state["odom"] = msg.pose.pose.position

        def on_tf(msg):
            with lock:
                for t in msg.transforms:
                    if t.header.frame_id == "base_link":
                        state["frames"].add(t.child_frame_id)

        subs = [rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag),
                rospy.Subscriber("/sim/ground_truth", Odometry, on_gt),
                rospy.Subscriber("/odom", Odometry, on_odom),
                rospy.Subscriber("/tf", TFMessage, on_tf)]
        cmd = rospy.Publisher("/cmd_vel", Twist, queue_size=1)
        twist = Twist()
        twist.linear.x = 0.3
        twist.linear.y = 0.1
        twist.angular.z = 0.05
        stop = threading.Event()

        def drive():
            while not stop.is_set():
                cmd.publish(twist)
                stop.wait(0.05)
        driver = threading.Thread(target=drive, daemon=True)
        driver.start()

        def check(name, body):
            started = time.time()
            try:
                body()
                message = ""
            except Failure as error:
                message = str(error)
            results.append((name, message, time.time() - started))
            return not message

        def subscriber():
            def rviz_subscribes():
                _, subscribers, _ = master.getSystemState()
                return "/rviz" in dict((t, n) for t, n in subscribers).get(TOPIC, [])
            wait(rviz_subscribes, TIMEOUT_S, "/rviz to subscribe to %s" % TOPIC)
            wait(lambda: state["built"] > 5, 15.0, "the node to build phase-space markers for rviz")
        if not check("subscriber", subscriber):
            return

        def moving():
            def moved():
                with lock:
                    gt, gt0 = state["gt"], state["gt0"]
                return gt is not None and math.hypot(gt.x - gt0.x, gt.y - gt0.y) > 1.0
            wait(moved, 30.0, "the robot to move 1 m (sim/ground_truth)")
            with lock:
                gt, odom = state["gt"], state["odom"]
            if odom is None or math.hypot(gt.x - odom.x, gt.y - odom.y) > 0.02:
                raise Failure("odom %s vs ground truth %s differ by more than 2 cm" % (odom, gt))
        check("moving", moving)

        def wheel_frames():
            wait(lambda: {"wheel_1", "wheel_2", "wheel_3"} <= state["frames"], 10.0,
                 "base_link -> wheel_1..3 on /tf (robot_state_publisher)")
        check("wheel_frames", wheel_frames)

        # Markers are drawn ~1.5 s after they first arrive; they arrive at 5 Hz.
        def namespaces():
            from rviz.srv import SendFilePath
            from std_msgs.msg import String
            saved = os.path.join(work, "saved.rviz")
            rospy.wait_for_service("/rviz/save_config", timeout=10.0)

            def all_received():
                response = rospy.ServiceProxy("/rviz/save_config", SendFilePath)(path=String(data=saved))
                if not response.success:
                    return False
                with open(saved) as f:
                    config = yaml.safe_load(f)
                displays = [d for d in config["Visualization Manager"]["Displays"]
                            if d.get("Class") == "rviz/MarkerArray"]
                received = set((displays[0].get("Namespaces") or {}).keys()) if displays else set()
                return all(ns in received for ns in EXPECTED_NAMESPACES)
            wait(all_received, 15.0, "rviz's saved config to list %s" % EXPECTED_NAMESPACES)
        check("namespaces", namespaces)

        # Drawing lags the messages (llvmpipe, ~1.5 s): screenshots every 0.5 s until two in a
        # row show the meshes; the second is the one kept.
        def screenshot():
            shot = os.path.join(work, "screenshot.png")
            counts = []
            deadline = time.time() + 20.0
            while time.time() < deadline:
                subprocess.run(["import", "-display", display, "-window", "root", shot], check=True, stdout=log,
                               stderr=log)
                counts.append(saturated_pixels(shot))
                if len(counts) >= 2 and min(counts[-2:]) > MIN_SATURATED_PIXELS:
                    break
                time.sleep(0.5)
            print("screenshot: %d saturated pixels" % counts[-1])
            if args.screenshot:
                shutil.copyfile(shot, args.screenshot)
            if counts[-1] <= MIN_SATURATED_PIXELS:
                raise Failure("only %d saturated pixels (splash alone ~%d, need > %d)"
                              % (counts[-1], SPLASH_SATURATED_PIXELS, MIN_SATURATED_PIXELS))
        check("screenshot", screenshot)
        stop.set()
        for s in subs:
            s.unregister()
    finally:
        for process in reversed(processes):
            if process.poll() is None:
                try:
                    if process is processes[0]:
                        process.terminate()
                    else:
                        os.killpg(process.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        for process in reversed(processes):
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                if process is processes[0]:
                    process.kill()
                else:
                    os.killpg(process.pid, signal.SIGKILL)
        log.close()
        print("logs in %s" % work)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--junit", required=True)
    parser.add_argument("--screenshot", help="also copy the screenshot here")
    return rviz_markers_test.run_and_report(run, parser.parse_args(), "rviz_simulated_robot_launch")


if __name__ == "__main__":
    sys.exit(main())

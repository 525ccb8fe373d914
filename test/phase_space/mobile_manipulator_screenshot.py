#!/usr/bin/env python3
"""Screenshots of the mobile manipulator's phase spaces in rviz, the arm folded and stretched.

For each pose ("in": elbow -90 deg, the forearm up; "out": the arm stretched to the right,
shoulder -90 deg, elbow 0) it starts its own Xvfb and ROS master (a free port, a CAN bus port
of its own), then `roslaunch kiwi_controller mobile_manipulator.launch rviz:=true` with the arm
held in that pose (an ~arm_trajectory of one waypoint), puts PAYLOAD_KG in the gripper
(frame forearm, (0.3, 0, 0)) on sim/payload and kiwi_controller/payload, drives
DRIVE_TWIST under cmd_vel, waits until kiwi_controller/limits reports the loaded model
(45 + PAYLOAD_KG kg) and rviz has drawn the phase spaces, and grabs the screen with
ImageMagick's `import`. Prints the model (mass, CoG) and the +x acceleration reserve of each
pose. Exit 1 when the stack did not start, the model did not change or rviz drew little.

Usage: mobile_manipulator_screenshot.py --out-dir DIR   (workspace sourced; /usr/bin/python3)
  writes DIR/mobile_manipulator_phase_space_in.png and _out.png;
scripts/make_images.sh runs it for docs/images/.
"""
import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rviz_markers_test import free_port, require_program, saturated_pixels, start_xvfb  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'support'))
from ros_test_support import ray_reserve  # noqa: E402

SCREEN = "1280x800x24"  # config/kiwi.rviz's window
START_TIMEOUT_S = 60.0
PAYLOAD_KG = 5.0
DRIVE_TWIST = (0.3, 0.0, 0.0)
DRAW_S = 4.0  # rviz draws markers ~1.5 s after they arrive; the phase-space thread runs at 5 Hz
POSES = {
    "in": {"shoulder_yaw_joint": 0.0, "elbow_joint": -1.5708},
    "out": {"shoulder_yaw_joint": -1.5708, "elbow_joint": 0.0},
}


class Failure(Exception):
    pass


def wait(condition, timeout_s, what):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.1)
    raise Failure("timed out after %.0f s waiting for %s" % (timeout_s, what))



def shoot(pose, png, work, log, processes):
    xvfb, display = start_xvfb(log, SCREEN)
    processes.append(xvfb)
    port = free_port()
    env = dict(os.environ, DISPLAY=display, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_HOSTNAME="127.0.0.1",
               ROS_LOG_DIR=os.path.join(work, "ros_log"))
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_HOSTNAME", "ROS_LOG_DIR")})
    arm = os.path.join(work, "arm_%s.yaml" % pose)
    with open(arm, "w") as f:
        positions = ", ".join("%s: %r" % kv for kv in POSES[pose].items())
        f.write("arm_trajectory:\n  - {t: 0.0, positions: {%s}}\n" % positions)
    bus = "udp://239.255.0.1:%d" % random.randint(34000, 34999)
    command = ["roslaunch", "-p", str(port), "kiwi_controller", "mobile_manipulator.launch", "rviz:=true",
               "arm_config:=" + arm, "can_interface:=" + bus]
    print("running: %s" % " ".join(command))
    processes.append(subprocess.Popen(command, env=env, stdout=log, stderr=log, start_new_session=True))
    import rosgraph
    master = rosgraph.Master("/kiwi_mobile_manipulator_screenshot")
    wait(master.is_online, START_TIMEOUT_S, "the ROS master")

    import rospy
    from geometry_msgs.msg import InertiaStamped, Twist
    from kiwi_controller.msg import Limits
    rospy.init_node("kiwi_mobile_manipulator_screenshot", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    state = {"limits": None}

    def on_limits(msg):
        with lock:
            state["limits"] = msg
    sub = rospy.Subscriber("/kiwi_controller/limits", Limits, on_limits)
    cmd = rospy.Publisher("/cmd_vel", Twist, queue_size=1)
    pubs = [rospy.Publisher(t, InertiaStamped, queue_size=1, latch=True)
            for t in ("/sim/payload", "/kiwi_controller/payload")]
    wait(lambda: state["limits"] is not None and all(p.get_num_connections() > 0 for p in pubs),
         START_TIMEOUT_S, "kiwi_controller/limits and the payload subscribers")

    def rviz_subscribes():
        _, subscribers, _ = master.getSystemState()
        return "/rviz" in dict((t, n) for t, n in subscribers).get("/kiwi_controller/phase_space", [])
    wait(rviz_subscribes, START_TIMEOUT_S, "/rviz to subscribe to /kiwi_controller/phase_space")
    payload = InertiaStamped()
    payload.header.frame_id = "forearm"
    payload.inertia.m = PAYLOAD_KG
    payload.inertia.com.x = 0.3
    for p in pubs:
        p.publish(payload)
    twist = Twist()
    twist.linear.x, twist.linear.y, twist.angular.z = DRIVE_TWIST
    loaded = 45.0 + PAYLOAD_KG

    def drive_until(condition, timeout_s, what):
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            cmd.publish(twist)
            if condition():
                return
            time.sleep(0.05)
        raise Failure("timed out after %.0f s waiting for %s" % (timeout_s, what))
    drive_until(lambda: abs(state["limits"].mass - loaded) < 1e-9 and state["limits"].measured_twist.x > 0.25,
                20.0, "the loaded model (%g kg) and 0.25 m/s" % loaded)
    end = time.time() + DRAW_S
    drive_until(lambda: time.time() > end, DRAW_S + 1.0, "rviz")
    with lock:
        m = state["limits"]
    shot = os.path.join(work, "screenshot_%s.png" % pose)
    subprocess.run(["import", "-display", display, "-window", "root", shot], check=True, stdout=log, stderr=log)
    count = saturated_pixels(shot)
    print("arm %s: mass %.1f kg, CoG (%.4f, %.4f, %.4f) m, I_z %.3f kg m^2, +x / +y acceleration reserve "
          "%.4f / %.4f m/s^2, %d saturated pixels -> %s"
          % (pose, m.mass, m.cog.x, m.cog.y, m.cog.z, m.inertia_z, ray_reserve(m.acceleration_space, (1, 0, 0)),
             ray_reserve(m.acceleration_space, (0, 1, 0)), count, png))
    cmd.publish(Twist())
    sub.unregister()
    os.replace(shot, png)
    if count < 20000:
        raise Failure("only %d saturated pixels: rviz drew little" % count)


def stop(processes):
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
    del processes[:]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", required=True, help="directory for the two PNGs")
    parser.add_argument("--pose", action="append", choices=sorted(POSES), help="only this pose (repeatable)")
    args = parser.parse_args()
    for program in ("rviz", "import", "roslaunch", "Xvfb"):
        require_program(program)
    poses = args.pose or ["in", "out"]
    os.makedirs(args.out_dir, exist_ok=True)  # the PNGs are moved there from the scratch folder
    if len(poses) > 1:  # one ROS node per process: one process per pose
        return max(subprocess.call([sys.executable, os.path.abspath(__file__), "--out-dir", args.out_dir,
                                    "--pose", pose]) for pose in poses)
    work = tempfile.mkdtemp(prefix="kiwi_mm_rviz_")
    log = open(os.path.join(work, "processes.log"), "w")
    try:
        processes = []
        try:
            shoot(poses[0], os.path.join(args.out_dir, "mobile_manipulator_phase_space_%s.png" % poses[0]), work, log,
                  processes)
        finally:
            stop(processes)
        return 0
    except Failure as error:
        print("mobile_manipulator_screenshot: %s (logs in %s)" % (error, work), file=sys.stderr)
        return 1
    finally:
        log.close()


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""rviz shows the phase-space markers: a script-driven test that writes JUnit XML.

Starts its own Xvfb (a free display, -displayfd), its own ROS master (a free port, so it
never meets another test's graph), kiwi_phase_space_demo with the robot YAML, and rviz with
config/kiwi.rviz under the fixed name /rviz. Then checks:
  1. subscriber: the master lists /rviz as a subscriber of /kiwi_controller/phase_space;
  2. namespaces: the config rviz saves (/rviz/save_config) lists every marker namespace
     the builder publishes under the MarkerArray display's "Namespaces";
  3. screenshot: `import -window root` has many more saturated pixels than the splash
     screen alone (~2.4k).
Missing programs (Xvfb, rviz, import) are failures, not skips.

Usage: rviz_markers_test.py --junit FILE --demo BIN --source-dir DIR [--screenshot PNG]
Run with /usr/bin/python3 (needs rospy, rviz.srv from python3-rviz, PIL, yaml).
"""
import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xml.sax.saxutils

EXPECTED_NAMESPACES = ["velocity_space", "accel_all", "accel_slip", "accel_torque", "accel_tip",
                       "requested", "limited", "wheel_forces", "axes"]
TOPIC = "/kiwi_controller/phase_space"
SPLASH_SATURATED_PIXELS = 2400
# The panel draws each space at a fixed size beside its labels (at phase_space_scale 1, the
# default, well above this in config/kiwi.rviz's view).
MIN_SATURATED_PIXELS = 10 * SPLASH_SATURATED_PIXELS
TIMEOUT_S = 30.0


class Failure(Exception):
    pass


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def require_program(name):
    path = shutil.which(name)
    if not path:
        raise Failure("%s is not installed (the set-up installs xvfb, rviz, imagemagick)" % name)
    return path


def start_xvfb(log, screen="1280x800x24"):
    read_fd, write_fd = os.pipe()
    process = subprocess.Popen([require_program("Xvfb"), "-displayfd", str(write_fd), "-screen", "0", screen,
                                "-nolisten", "tcp"], pass_fds=(write_fd,), stdout=log, stderr=log)
    os.close(write_fd)
    display = b""
    deadline = time.time() + 10
    while not display.endswith(b"\n") and time.time() < deadline:
        chunk = os.read(read_fd, 16)
        if not chunk:
            break
        display += chunk
    os.close(read_fd)
    if not display.strip():
        process.kill()
        raise Failure("Xvfb did not report a display")
    return process, ":" + display.decode().strip()


def saturated_pixels(png_path):
    from PIL import Image
    image = Image.open(png_path).convert("HSV")
    return sum(1 for h, s, v in image.getdata() if s > 100 and v > 60)


def write_junit(path, results, total_s, suite="rviz_phase_space_markers"):
    failures = sum(1 for _, message, _ in results if message)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<testsuite name="%s" tests="%d" failures="%d" errors="0" time="%.2f">'
             % (suite, len(results), failures, total_s)]
    for name, message, seconds in results:
        lines.append('  <testcase classname="%s" name="%s" time="%.2f">' % (suite, name, seconds))
        if message:
            lines.append('    <failure message=%s/>' % xml.sax.saxutils.quoteattr(message))
        lines.append("  </testcase>")
    lines.append("</testsuite>")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def run(args, results):
    import yaml
    work = tempfile.mkdtemp(prefix="kiwi_rviz_test_")
    log = open(os.path.join(work, "processes.log"), "w")
    processes = []
    try:
        for program in ("rviz", "import", "roscore"):
            require_program(program)
        if not os.access(args.demo, os.X_OK):
            raise Failure("demo publisher %s is not built" % args.demo)
        xvfb, display = start_xvfb(log)
        processes.append(xvfb)
        env = dict(os.environ)
        env["DISPLAY"] = display
        env["ROS_MASTER_URI"] = "http://127.0.0.1:%d" % free_port()
        env["ROS_HOSTNAME"] = "127.0.0.1"
        env["ROS_LOG_DIR"] = os.path.join(work, "ros_log")
        os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_HOSTNAME", "ROS_LOG_DIR")})
        port = int(env["ROS_MASTER_URI"].rsplit(":", 1)[1])
        processes.append(subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=log, stderr=log,
                                          start_new_session=True))
        import rosgraph
        master = rosgraph.Master("/kiwi_rviz_test")
        deadline = time.time() + TIMEOUT_S
        while not master.is_online():
            if time.time() > deadline:
                raise Failure("the ROS master did not start")
            time.sleep(0.1)
        with open(os.path.join(args.source_dir, "config", "ethon.yaml")) as f:
            master.setParam("/kiwi_phase_space_demo/robot", yaml.safe_load(f)["robot"])
        processes.append(subprocess.Popen([args.demo, "__name:=kiwi_phase_space_demo", "_rate_hz:=4.0"], env=env,
                                          stdout=log, stderr=log, start_new_session=True))
        processes.append(subprocess.Popen(["rviz", "-d", os.path.join(args.source_dir, "config", "kiwi.rviz"),
                                           "__name:=rviz"], env=env, stdout=log, stderr=log, start_new_session=True))

        # 1. rviz subscribes to the marker topic.
        started = time.time()
        message = "rviz never subscribed to %s" % TOPIC
        while time.time() < deadline:
            _, subscribers, _ = master.getSystemState()
            if "/rviz" in dict((topic, nodes) for topic, nodes in subscribers).get(TOPIC, []):
                message = ""
                break
            if processes[-1].poll() is not None:
                message = "rviz exited with %s (see %s)" % (processes[-1].returncode, log.name)
                break
            time.sleep(0.2)
        results.append(("subscriber", message, time.time() - started))
        if message:
            return

        # Markers are drawn ~1.5 s after they arrive; the demo publishes at 4 Hz.
        time.sleep(4.0)

        # 2. The namespaces rviz has received, from its saved config.
        started = time.time()
        import rospy
        from rviz.srv import SendFilePath
        from std_msgs.msg import String
        saved = os.path.join(work, "saved.rviz")
        message = ""
        try:
            rospy.wait_for_service("/rviz/save_config", timeout=10.0)
            response = rospy.ServiceProxy("/rviz/save_config", SendFilePath)(path=String(data=saved))
            if not response.success:
                raise Failure("/rviz/save_config answered failure")
            with open(saved) as f:
                config = yaml.safe_load(f)
            displays = [d for d in config["Visualization Manager"]["Displays"] if d.get("Class") == "rviz/MarkerArray"]
            received = set((displays[0].get("Namespaces") or {}).keys()) if displays else set()
            missing = [ns for ns in EXPECTED_NAMESPACES if ns not in received]
            if missing:
                message = "namespaces missing from rviz's saved config: %s (got %s)" % (missing, sorted(received))
        except (Failure, rospy.ROSException, OSError, KeyError) as error:
            message = "save_config: %s" % error
        results.append(("namespaces", message, time.time() - started))

        # 3. The screenshot shows the shaded meshes.
        started = time.time()
        shot = os.path.join(work, "screenshot.png")
        subprocess.run(["import", "-display", display, "-window", "root", shot], check=True, stdout=log, stderr=log)
        count = saturated_pixels(shot)
        if args.screenshot:
            shutil.copyfile(shot, args.screenshot)
        message = "" if count > MIN_SATURATED_PIXELS else (
            "only %d saturated pixels (splash alone ~%d, need > %d)" % (count, SPLASH_SATURATED_PIXELS, MIN_SATURATED_PIXELS))
        print("screenshot: %d saturated pixels" % count)
        results.append(("screenshot", message, time.time() - started))
    finally:
        for process in reversed(processes):
            if process.poll() is None:
                try:
                    os.killpg(process.pid, signal.SIGINT) if process is not processes[0] else process.terminate()
                except ProcessLookupError:
                    pass
        for process in reversed(processes):
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL) if process is not processes[0] else process.kill()
        log.close()
        print("logs in %s" % work)


def run_and_report(run_test, args, suite):
    """Runs run_test(args, results), writes args.junit and prints each result; the exit status
    (0 only when there are results and none failed)."""
    results = []
    start = time.time()
    try:
        run_test(args, results)
    except Exception as error:  # any set-up failure is a test failure, never a skip
        results.append(("setup", "%s: %s" % (type(error).__name__, error), 0.0))
    write_junit(args.junit, results, time.time() - start, suite)
    for name, message, _ in results:
        print("%s: %s" % (name, message or "ok"))
    return 0 if results and not any(m for _, m, _ in results) else 1


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--junit", required=True)
    parser.add_argument("--demo", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--screenshot", help="also copy the screenshot here")
    return run_and_report(run, parser.parse_args(), "rviz_phase_space_markers")


if __name__ == "__main__":
    sys.exit(main())

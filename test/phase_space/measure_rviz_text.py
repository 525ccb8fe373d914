#!/usr/bin/env python3
"""Measures how wide rviz draws TEXT_VIEW_FACING markers, for the phase-space layout's text model
(rvizTextSize, test_phase_space_markers.cpp's TextSizeMatchesRviz).

Starts its own Xvfb and ROS master, rviz on a generated config (fixed frame map, TopDownOrtho at
100 px/m, no grid, one MarkerArray display) and publishes the given texts 0.5 m high, one per row
1 m apart, centred at x = 0. From a screenshot it prints, per text, the width from the first to
the last lit pixel column in metres, as a C initialiser line for the test.

Usage: measure_rviz_text.py [TEXT ...]   (workspace sourced; /usr/bin/python3)
"""
import os
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rviz_markers_test import free_port, start_xvfb  # noqa: E402

PX_PER_M = 100.0
HEIGHT_M = 0.5
DEFAULT_TEXTS = ["requested 0.90 m/s, 0.30 rad/s", "dvx/dt 1.80 m/s^2", "velocity: lambda 3.51",
                 "wheel 1: drive -12.3 N, load 127.0 N", "MMMM WWWW iiii"]

CONFIG = """Panels:
  - Class: rviz/Displays
    Name: Displays
Visualization Manager:
  Class: ""
  Displays:
    - Class: rviz/MarkerArray
      Name: Texts
      Enabled: true
      Marker Topic: /texts
      Queue Size: 10
  Global Options:
    Background Color: 0; 0; 0
    Fixed Frame: map
  Views:
    Current:
      Class: rviz/TopDownOrtho
      Scale: %g
      X: 0
      Y: %g
      Angle: 0
Window Geometry:
  Height: 1000
  Width: 1600
  Hide Left Dock: true
  Displays:
    collapsed: true
  X: 0
  Y: 0
"""


def main():
    if any(a in ("-h", "--help") for a in sys.argv[1:]):
        print(__doc__)
        return 0
    texts = sys.argv[1:] or DEFAULT_TEXTS
    work = tempfile.mkdtemp(prefix="kiwi_rviz_text_")
    log = open(os.path.join(work, "processes.log"), "w")
    processes = []
    try:
        xvfb, display = start_xvfb(log, "1600x1000x24")
        processes.append(xvfb)
        port = free_port()
        env = dict(os.environ, DISPLAY=display, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_HOSTNAME="127.0.0.1",
                   ROS_LOG_DIR=os.path.join(work, "ros_log"))
        os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_HOSTNAME", "ROS_LOG_DIR")})
        processes.append(subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=log, stderr=log,
                                          start_new_session=True))
        import rosgraph
        master = rosgraph.Master("/kiwi_measure_rviz_text")
        while not master.is_online():
            time.sleep(0.1)
        config = os.path.join(work, "texts.rviz")
        with open(config, "w") as f:
            f.write(CONFIG % (PX_PER_M, -len(texts) / 2.0))
        processes.append(subprocess.Popen(["rviz", "-d", config, "__name:=rviz"], env=env, stdout=log, stderr=log,
                                          start_new_session=True))
        import rospy
        from visualization_msgs.msg import Marker, MarkerArray
        rospy.init_node("kiwi_measure_rviz_text", anonymous=True, disable_signals=True)
        # rviz draws nothing until its fixed frame is on tf.
        import tf2_ros
        from geometry_msgs.msg import TransformStamped
        broadcaster = tf2_ros.StaticTransformBroadcaster()
        identity = TransformStamped()
        identity.header.stamp = rospy.Time.now()
        identity.header.frame_id, identity.child_frame_id = "map", "texts"
        identity.transform.rotation.w = 1.0
        broadcaster.sendTransform(identity)
        pub = rospy.Publisher("/texts", MarkerArray, queue_size=1, latch=True)
        array = MarkerArray()
        for i, text in enumerate(texts):
            m = Marker()
            m.header.frame_id = "map"
            m.ns, m.id, m.type, m.action = "texts", i, Marker.TEXT_VIEW_FACING, Marker.ADD
            m.pose.position.y = -float(i)
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = HEIGHT_M
            m.color.r = m.color.g = m.color.b = m.color.a = 1.0
            m.text = text
            array.markers.append(m)
        # rviz (1.14, llvmpipe) draws no texts of an array that holds only texts: a dark
        # red cube below them (too dark to count as lit) makes it draw them.
        cube = Marker()
        cube.header.frame_id = "map"
        cube.ns, cube.id, cube.type, cube.action = "cube", 0, Marker.CUBE, Marker.ADD
        cube.pose.position.y = -float(len(texts))
        cube.pose.orientation.w = 1.0
        cube.scale.x = cube.scale.y = cube.scale.z = 0.3
        cube.color.r = cube.color.a = 1.0
        array.markers.append(cube)
        deadline = time.time() + 30
        while pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.1)
        # Sent a few times: rviz may not draw what arrives while it is still starting.
        for _ in range(12):
            pub.publish(array)
            time.sleep(0.5)
        shot = os.path.join(work, "texts.png")
        subprocess.run(["import", "-display", display, "-window", "root", shot], check=True, stdout=log, stderr=log)
        from PIL import Image
        image = Image.open(shot).convert("L")
        # The render panel: the columns and rows that are mostly black background (the
        # window's widgets are light, with black writing).
        w, h = image.size
        pixels = image.load()
        columns = [x for x in range(w) if sum(pixels[x, y] == 0 for y in range(0, h, 4)) > h / 8]
        rows = [y for y in range(h) if sum(pixels[x, y] == 0 for x in range(columns[0], columns[-1], 4))
                > (columns[-1] - columns[0]) / 8]
        image = image.crop((columns[0] + 2, rows[0] + 2, columns[-1] - 2, rows[-1] - 2))
        w, h = image.size
        pixels = image.load()
        # Rows of lit pixels, grouped into bands (one per text, top to bottom).
        lit = set(y for y in range(h) if any(pixels[x, y] > 128 for x in range(w)))
        bands, start = [], None
        for y in range(h + 1):
            on = y in lit
            if on and start is None:
                start = y
            if not on and start is not None:
                bands.append((start, y))
                start = None
        bands = [b for b in bands if b[1] - b[0] >= 5]
        if len(bands) != len(texts):
            print("found %d bands for %d texts (screenshot %s)" % (len(bands), len(texts), shot))
            return 1
        entries = []
        for (y0, y1), text in zip(bands, texts):
            columns = [x for x in range(w) if any(pixels[x, y] > 128 for y in range(y0, y1))]
            width_m = (columns[-1] - columns[0] + 1) / PX_PER_M
            entries.append('{"%s", %.3f}' % (text.replace('"', '\\"'), width_m))
        print("#define MEASURED_TEXT_WIDTHS " + ", ".join(entries))
        print("(screenshot %s)" % shot)
        return 0
    finally:
        for process in reversed(processes[1:]):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGINT)
        for process in reversed(processes[1:]):
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
        if processes:
            processes[0].terminate()
            processes[0].wait(timeout=10)
        log.close()


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""kiwi_world_sim on a map_server map (worlds/warehouse.yaml).

- `map` is latched: a subscriber that comes after the node published gets it, frame `map`,
  420 x 300 cells of 0.05 m from (-3.5, -7.5), and the cells are the PGM's pixels read
  here independently (254 free, 0 occupied, 205 unknown; image row 0 = the map's top).
- With the robot at the map's origin the scan has the map laser (720 beams of 0.5 deg over
  360 deg, 8 m) and its beam along +x ends on the first shelving row, 1.5 m away (bx 4.5 in
  make_warehouse.py; the robot is at bx 3.0), within the noise; no collision there.
- A map with a bad field makes the node exit with status 1 and one line naming the field.
"""
import math
import os
import subprocess
import tempfile
import threading
import time
import unittest

import rospy
import rostest
from catkin.find_in_workspaces import find_in_workspaces
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool

WAIT_S = 10.0  # wall clock


def package_file(*parts):
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', *parts)


def read_pgm(path):
    with open(path, 'rb') as f:
        data = f.read()
    tokens, pos = [], 0
    while len(tokens) < 4:  # magic, width, height, maxval (comments skipped)
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b'#':
            pos = data.index(b'\n', pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        tokens.append(data[pos:end])
        pos = end
    assert tokens[0] == b'P5' and tokens[3] == b'255'
    width, height = int(tokens[1]), int(tokens[2])
    return width, height, data[pos + 1:pos + 1 + width * height]


def wait_for(predicate):
    deadline = time.time() + WAIT_S
    while time.time() < deadline and not predicate():
        time.sleep(0.02)
    return predicate()


class WorldSimMap(unittest.TestCase):
    def test_map_is_latched_with_the_pixels(self):
        got = []
        rospy.Subscriber('map', OccupancyGrid, got.append)
        self.assertTrue(wait_for(lambda: got), 'no map within %g s' % WAIT_S)
        m = got[0]
        self.assertEqual(m.header.frame_id, 'map')
        self.assertEqual((m.info.width, m.info.height), (420, 300))
        self.assertAlmostEqual(m.info.resolution, 0.05, places=6)
        self.assertAlmostEqual(m.info.origin.position.x, -3.5)
        self.assertAlmostEqual(m.info.origin.position.y, -7.5)
        self.assertAlmostEqual(m.info.origin.orientation.w, 1.0)
        width, height, pixels = read_pgm(package_file('worlds', 'warehouse.pgm'))
        self.assertEqual((width, height), (420, 300))
        expected = {254: 0, 0: 100, 205: -1}
        wrong = 0
        for row in range(height):
            for col in range(width):
                wrong += m.data[(height - 1 - row) * width + col] != expected[pixels[row * width + col]]
        self.assertEqual(wrong, 0)
        # Latched: a second subscriber, long after the publication, gets it too.
        again = []
        rospy.Subscriber('map', OccupancyGrid, again.append)
        self.assertTrue(wait_for(lambda: again), 'the map is not latched')
        self.assertEqual(len(again[0].data), 420 * 300)

    def test_scan_from_the_origin(self):
        scans, collisions = [], []
        rospy.Subscriber('scan', LaserScan, scans.append)
        rospy.Subscriber('sim/collision', Bool, collisions.append)
        pub = rospy.Publisher('sim/ground_truth', Odometry, queue_size=1)
        odom = Odometry()
        odom.header.frame_id = 'odom'
        odom.pose.pose.orientation.w = 1.0

        def publish():
            odom.header.stamp = rospy.Time.now()
            pub.publish(odom)
            return bool(scans)

        deadline = time.time() + WAIT_S
        while time.time() < deadline and not publish():
            time.sleep(0.05)
        self.assertTrue(scans, 'no scan within %g s' % WAIT_S)
        s = scans[0]
        self.assertEqual(len(s.ranges), 720)
        self.assertAlmostEqual(s.angle_increment, math.radians(0.5), places=6)
        self.assertAlmostEqual(s.angle_min, -math.pi, places=6)
        self.assertAlmostEqual(s.range_max, 8.0, places=6)
        ahead = s.ranges[360]  # angle_min + 360 x 0.5 deg = 0
        self.assertLess(abs(ahead - 1.5), 0.03, 'beam along +x: %g m' % ahead)
        self.assertTrue(wait_for(lambda: collisions))
        self.assertFalse(collisions[0].data)

    def test_bad_map_refused_with_one_line(self):
        binary = find_in_workspaces(['libexec'], 'kiwi_controller', 'kiwi_world_sim',
                                    first_matching_workspace_only=True)[0]
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, 'bad.yaml')
            with open(path, 'w') as f:
                f.write('image: %s\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n'
                        'occupied_thresh: 0.65\nfree_thresh: 1.5\n' % package_file('worlds', 'warehouse.pgm'))
            out = subprocess.run([binary, '__name:=kiwi_world_sim_bad', '_world_file:=' + path],
                                 capture_output=True, text=True, timeout=WAIT_S)
        self.assertEqual(out.returncode, 1, out.stdout + out.stderr)
        lines = [l for l in (out.stdout + out.stderr).splitlines() if 'FATAL' in l]
        self.assertEqual(len(lines), 1, out.stdout + out.stderr)
        self.assertIn("bad.yaml: 'free_thresh' must be in [0, 1]", lines[0])


if __name__ == '__main__':
    rospy.init_node('world_sim_map_test')
    threading.Thread(target=rospy.spin, daemon=True).start()
    rostest.rosrun('kiwi_controller', 'world_sim_map', WorldSimMap)

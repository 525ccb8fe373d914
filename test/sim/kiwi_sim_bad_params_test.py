#!/usr/bin/python3
"""kiwi_sim's arm and mass parameters (test/sim/kiwi_sim_bad_params.test): each case sets the
private parameters of a fresh node name, runs kiwi_sim, and expects exit status 1 and exactly
the one line on stderr (docs/simulator.md, "Arm and payloads")."""
import subprocess
import unittest

import rosgraph
import rospy
import rostest
import yaml

PKG = "kiwi_controller"

GOOD_WAYPOINT = {"t": 0.0, "positions": {"elbow_joint": 0.5}}
CASES = [
    ("trajectory_without_urdf", {"arm_trajectory": [GOOD_WAYPOINT]},
     "kiwi_sim: ~arm_trajectory: needs ~mass_from_urdf: true (the arm's links come from robot_description)"),
    ("unknown_joint", {"mass_from_urdf": True, "arm_trajectory": [{"t": 0.0, "positions": {"wrist": 1.0}}]},
     "kiwi_sim: ~arm_trajectory[0] positions: unknown joint 'wrist' (not a moving joint of robot_description)"),
    ("wheel_joint", {"mass_from_urdf": True, "arm_trajectory": [{"t": 0.0, "positions": {"wheel_1_joint": 1.0}}]},
     "kiwi_sim: ~arm_trajectory[0] positions: 'wheel_1_joint' is a wheel joint, not an arm joint"),
    ("time_back", {"mass_from_urdf": True, "arm_trajectory": [{"t": 2.0, "positions": {}}, {"t": 1.0, "positions": {}}]},
     "kiwi_sim: ~arm_trajectory[1] t: must be greater than the previous waypoint's (2, got 1)"),
    ("no_positions", {"mass_from_urdf": True, "arm_trajectory": [{"t": 0.0}]},
     "kiwi_sim: ~arm_trajectory[0]: must be {t: seconds, positions: {joint: value}}"),
    ("extra_key", {"mass_from_urdf": True, "arm_trajectory": [{"t": 0.0, "positions": {}, "speed": 1}]},
     "kiwi_sim: ~arm_trajectory[0]: unknown key 'speed'"),
    ("not_a_list", {"mass_from_urdf": True, "arm_trajectory": 3},
     "kiwi_sim: ~arm_trajectory: must be a list of {t: seconds, positions: {joint: value}}"),
    ("wheel_joints_wrong", {"mass_from_urdf": True, "wheel_joints": ["w1", "w2", "w3"]},
     "kiwi_sim: ~wheel_joints: 'w1' is not a moving joint of robot_description"),
    # sim.friction_regions and sim.imu through rosparam (docs/simulator.md)
    ("region_two_points", {"sim": {"friction_regions": [
        {"polygon": [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], "mu": 0.12},
        {"polygon": [[0.0, 0.0], [1.0, 0.0]], "mu": 0.3}]}},
     "kiwi_sim: ~sim.friction_regions[1].polygon: needs >= 3 points (got 2)"),
    ("region_mu_zero", {"sim": {"friction_regions": [{"polygon": [[0, 0], [1, 0], [1, 1]], "mu": 0}]}},
     "kiwi_sim: ~sim.friction_regions[0].mu: must be a finite number > 0 (got 0)"),
    ("region_bow_tie", {"sim": {"friction_regions": [{"polygon": [[0, 0], [2, 2], [2, 0], [0, 1]], "mu": 0.2}]}},
     "kiwi_sim: ~sim.friction_regions[0].polygon: edges 0 and 2 cross (self-intersecting)"),
    ("imu_rate", {"sim": {"imu": {"enabled": True, "rate_hz": 300}}},
     "kiwi_sim: ~sim.imu.rate_hz: must divide sim.physics_rate_hz (1000; got 300)"),
]


class KiwiSimBadParams(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("kiwi_sim_bad_params_test")
        with open(rospy.get_param("~robot_yaml")) as f:
            cls.robot = yaml.safe_load(f)["robot"]

    def run_case(self, name, params, expected):
        node = "/kiwi_sim_bad_%s" % name
        rospy.set_param(node + "/robot", self.robot)
        for key, value in params.items():
            rospy.set_param(node + "/" + key, value)
        r = subprocess.run(["rosrun", PKG, "kiwi_sim", "__name:=" + node.lstrip("/")],
                           capture_output=True, text=True, timeout=20)
        lines = [l for l in r.stderr.splitlines() if l.startswith("kiwi_sim: ")]
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertEqual(lines, [expected], r.stderr)

    def test_cases(self):
        for name, params, expected in CASES:
            with self.subTest(name):
                self.run_case(name, params, expected)


if __name__ == "__main__":
    rostest.rosrun(PKG, "kiwi_sim_bad_params", KiwiSimBadParams)

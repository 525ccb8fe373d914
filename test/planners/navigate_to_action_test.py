#!/usr/bin/python3
"""The planner's NavigateTo action on the whole stack (navigate_to_action.test).

Asserted, with the numbers in the messages:
1. A goal 2.6 m away in `map` (free space of config/demo_world.yaml) is REACHED: the result's
   outcome and empty reason, the ground truth within 0.15 m + 0.05 m of the goal, feedback
   received (> 5 messages) whose distance_remaining_m starts within 0.5 m of the straight
   distance and ends below 0.5 m, top_speed_mps > 0.1 m/s; result time_s > 0 and distance_m
   within 30 % of the ground truth's path length.
2. A goal 0.15 m from the pillar (a circle of radius 0.3 m at (5.0, 4.2)), closer than the robot's
   radius, ends NO_PATH with the reason naming it ("within the robot radius"), within 2 s, and
   the robot does not move; a goal inside the pillar ends NO_PATH "inside an obstacle".
3. A goal stamped in frame `base_footprint_nowhere` ends BAD_GOAL with the frame in the reason.
4. A far goal, cancelled once the robot drives faster than 0.2 m/s: the result is CANCELLED,
   and the ground truth's speed falls below 0.02 m/s within v0/0.62 + 1.0 s (Ethon's smallest
   deceleration reserve, kiwi_design report accel_min, plus the controller's and the simulator's latency), with no collision.
"""
import math
import threading
import time
import unittest

import actionlib
import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from kiwi_controller.msg import NavigateToAction, NavigateToGoal, NavigateToResult
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool

START = (1.0, 1.0)


def goal_at(x, y, frame="map"):
    g = NavigateToGoal()
    g.target_pose = PoseStamped()
    g.target_pose.header.frame_id = frame
    g.target_pose.pose.position.x = x
    g.target_pose.pose.position.y = y
    g.target_pose.pose.orientation.w = 1.0
    return g


class NavigateToActionTest(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.truth = None
        self.path_m = 0.0
        self.collision = False
        rospy.Subscriber("sim/ground_truth", Odometry, self.on_truth)
        rospy.Subscriber("sim/collision", Bool, self.on_collision)
        self.client = actionlib.SimpleActionClient("navigate_to", NavigateToAction)
        self.assertTrue(self.client.wait_for_server(rospy.Duration(40.0)), "no navigate_to action server")
        self.wait_for(lambda: self.truth is not None, 20.0, "no sim/ground_truth")

    def on_truth(self, msg):
        with self.lock:
            # The simulator's odom frame starts at `start` in map.
            p = (msg.pose.pose.position.x + START[0], msg.pose.pose.position.y + START[1])
            if self.truth is not None:
                self.path_m += math.hypot(p[0] - self.truth[0], p[1] - self.truth[1])
            v = math.hypot(msg.twist.twist.linear.x, msg.twist.twist.linear.y)
            self.truth = (p[0], p[1], v)

    def on_collision(self, msg):
        if msg.data:
            self.collision = True

    def wait_for(self, cond, timeout_s, what):
        end = time.time() + timeout_s
        while time.time() < end and not rospy.is_shutdown():
            with self.lock:
                if cond():
                    return
            time.sleep(0.02)
        self.fail("timed out after %.0f s waiting for %s" % (timeout_s, what))

    def test_goal_refusals_and_cancel(self):
        # 1. reached, with feedback
        feedback = []
        gx, gy = 3.6, 1.0
        path0 = self.path_m
        self.client.send_goal(goal_at(gx, gy), feedback_cb=lambda f: feedback.append(f))
        self.assertTrue(self.client.wait_for_result(rospy.Duration(60.0)), "goal 1 not finished in 60 s")
        r = self.client.get_result()
        self.assertEqual(r.outcome, NavigateToResult.REACHED, "goal 1: outcome %d reason '%s'" % (r.outcome, r.reason))
        self.assertEqual(r.reason, "")
        with self.lock:
            err = math.hypot(self.truth[0] - gx, self.truth[1] - gy)
            driven = self.path_m - path0
        self.assertLess(err, 0.20, "goal 1: ground truth %.3f m from the goal" % err)
        self.assertGreater(len(feedback), 5, "goal 1: %d feedback messages" % len(feedback))
        straight = math.hypot(gx - START[0], gy - START[1])
        self.assertLess(abs(feedback[0].distance_remaining_m - straight), 0.5,
                        "first feedback %.2f m vs straight %.2f m" % (feedback[0].distance_remaining_m, straight))
        self.assertLess(feedback[-1].distance_remaining_m, 0.5, "last feedback %.2f m" % feedback[-1].distance_remaining_m)
        self.assertGreater(max(f.top_speed_mps for f in feedback), 0.1)
        self.assertGreater(r.time_s, 0.0)
        self.assertLess(abs(r.distance_m - driven), 0.3 * driven + 0.05,
                        "result distance %.2f m vs ground truth %.2f m" % (r.distance_m, driven))

        # 2. too close to the pillar, and inside it: no path, no motion (from rest: a planner may
        # end goal 1 still creeping below its stopped speed)
        self.wait_for(lambda: self.truth[2] < 0.01, 10.0, "rest after goal 1")
        with self.lock:
            before = self.truth
        t0 = time.time()
        self.client.send_goal(goal_at(5.0, 4.65))
        self.assertTrue(self.client.wait_for_result(rospy.Duration(5.0)), "goal 2 not finished in 5 s")
        r = self.client.get_result()
        self.assertEqual(r.outcome, NavigateToResult.NO_PATH, "goal 2: outcome %d reason '%s'" % (r.outcome, r.reason))
        self.assertIn("within the robot radius", r.reason)
        self.assertLess(time.time() - t0, 2.0)
        self.client.send_goal(goal_at(5.0, 4.2))
        self.assertTrue(self.client.wait_for_result(rospy.Duration(5.0)), "goal 2b not finished in 5 s")
        r = self.client.get_result()
        self.assertEqual(r.outcome, NavigateToResult.NO_PATH, "goal 2b: outcome %d reason '%s'" % (r.outcome, r.reason))
        self.assertIn("inside an obstacle", r.reason)
        with self.lock:
            moved = math.hypot(self.truth[0] - before[0], self.truth[1] - before[1])
        self.assertLess(moved, 0.05, "goal 2: the robot moved %.3f m" % moved)

        # 3. unknown frame
        self.client.send_goal(goal_at(4.0, 1.0, frame="base_footprint_nowhere"))
        self.assertTrue(self.client.wait_for_result(rospy.Duration(5.0)))
        r = self.client.get_result()
        self.assertEqual(r.outcome, NavigateToResult.BAD_GOAL, "goal 3: outcome %d" % r.outcome)
        self.assertIn("base_footprint_nowhere", r.reason)

        # 4. cancel while driving: a controlled stop
        self.client.send_goal(goal_at(8.6, 1.2))
        self.wait_for(lambda: self.truth[2] > 0.2, 30.0, "goal 4: speed above 0.2 m/s")
        with self.lock:
            v0 = self.truth[2]
        t_cancel = time.time()
        self.client.cancel_goal()
        self.assertTrue(self.client.wait_for_result(rospy.Duration(5.0)), "goal 4: no result after cancel")
        r = self.client.get_result()
        self.assertEqual(r.outcome, NavigateToResult.CANCELLED, "goal 4: outcome %d" % r.outcome)
        # Ethon's smallest deceleration reserve at rest is 0.62 m/s^2 (kiwi_design report:
        # accel_min); 1 s covers the planner's, the controller's and the simulator's latency.
        bound_s = v0 / 0.62 + 1.0
        self.wait_for(lambda: self.truth[2] < 0.02, bound_s, "goal 4: stop within %.2f s of the cancel" % bound_s)
        rospy.loginfo("cancel at %.2f m/s: stopped after %.2f s", v0, time.time() - t_cancel)
        self.assertFalse(self.collision, "a collision during the test")


if __name__ == "__main__":
    rospy.init_node("navigate_to_action_test")
    rostest.rosrun("kiwi_controller", "navigate_to_action", NavigateToActionTest)

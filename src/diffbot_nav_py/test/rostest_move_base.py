#!/usr/bin/python3
"""rostest client for move_base with the kinematic stand-in (move_base_standin.py).

~scenario: reach (two goals round the wall of the room), obstacle (an obstacle only the scan sees
stands on the straight line), wall_goal (a goal inside a wall), recovery (boxed in: the recovery
sequence then abort), cancel (cancel mid-way: the robot stops).
"""
import math
import threading
import unittest

import actionlib
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped, Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal, RecoveryStatus
from nav_msgs.msg import Odometry, Path
from nav_msgs.srv import GetPlan
from std_msgs.msg import Int32

from diffbot_base.conversions import quaternion_to_yaw as yaw_of, yaw_to_quaternion
from diffbot_base.geometry import wrap_angle

PKG = "diffbot_nav_py"


def goal(x, y, yaw):
    g = MoveBaseGoal()
    g.target_pose.header.frame_id = "map"
    g.target_pose.header.stamp = rospy.Time.now()
    g.target_pose.pose.position.x, g.target_pose.pose.position.y = x, y
    g.target_pose.pose.orientation = yaw_to_quaternion(yaw)
    return g


class MoveBaseTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("move_base_test")
        cls.scenario = rospy.get_param("~scenario")
        cls.lock = threading.Lock()
        cls.truth = None
        cls.cmds = []
        cls.recoveries = []
        cls.plans = []
        cls.collisions = 0
        rospy.Subscriber("base_pose_ground_truth", Odometry, cls.on_truth, queue_size=5)
        rospy.Subscriber("cmd_vel", Twist, cls.on_cmd, queue_size=50)
        rospy.Subscriber("move_base/recovery_status", RecoveryStatus, cls.on_recovery, queue_size=10)
        rospy.Subscriber("move_base/NavfnROS/plan", Path, cls.on_plan, queue_size=5)
        rospy.Subscriber("standin/collisions", Int32, cls.on_collision, queue_size=5)
        cls.client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        assert cls.client.wait_for_server(rospy.Duration(30.0)), "no move_base action server"
        rospy.sleep(3.0)                        # costmaps receive the map and the first scans

    @classmethod
    def on_truth(cls, msg):
        with cls.lock:
            p = msg.pose.pose
            cls.truth = (p.position.x, p.position.y, yaw_of(p.orientation))

    @classmethod
    def on_cmd(cls, msg):
        with cls.lock:
            cls.cmds.append((rospy.Time.now().to_sec(), msg.linear.x, msg.angular.z))

    @classmethod
    def on_recovery(cls, msg):
        with cls.lock:
            cls.recoveries.append(msg.recovery_behavior_name)

    @classmethod
    def on_plan(cls, msg):
        with cls.lock:
            cls.plans.append([(p.pose.position.x, p.pose.position.y) for p in msg.poses])

    @classmethod
    def on_collision(cls, msg):
        with cls.lock:
            cls.collisions = msg.data

    def send_and_wait(self, g, timeout):
        self.client.send_goal(g)
        self.assertTrue(self.client.wait_for_result(rospy.Duration(timeout)), "no result in time")
        return self.client.get_state(), self.client.get_goal_status_text()

    def assert_at(self, x, y, yaw, tol_xy=0.3, tol_yaw=0.35):
        with self.lock:
            tx, ty, tyaw = self.truth
        self.assertLessEqual(math.hypot(tx - x, ty - y), tol_xy, f"robot at ({tx:.2f}, {ty:.2f})")
        self.assertLessEqual(abs(wrap_angle(tyaw - yaw)), tol_yaw)

    def last_cmd_is_zero_after(self, seconds):
        rospy.sleep(seconds)
        with self.lock:
            self.assertTrue(self.cmds, "no cmd_vel at all")
            _, v, w = self.cmds[-1]
        self.assertEqual((v, w), (0.0, 0.0))

    def test_scenario(self):
        getattr(self, "run_" + self.scenario)()

    def run_reach(self):
        # around the end of the wall (x = 3 m, up to y = 2.6 m): thesis experiment 2
        # (a goal right behind the wall end, e.g. (4.0, 1.0), makes the robot turn tightly round
        # the corner; see docs/move_base.md "Known problems")
        state, text = self.send_and_wait(goal(4.2, 3.2, 0.0), 100.0)
        self.assertEqual(state, GoalStatus.SUCCEEDED, text)
        self.assertEqual(text, "Goal reached.")
        self.assert_at(4.2, 3.2, 0.0)
        plan = self.plans[-1]
        self.assertTrue(any(y > 2.6 for _, y in plan), "the plan does not go round the wall")
        self.last_cmd_is_zero_after(0.5)
        self.assertEqual(self.collisions, 0)
        # make_plan while idle answers with a plan ending at the goal
        make_plan = rospy.ServiceProxy("move_base/make_plan", GetPlan)
        start, end = PoseStamped(), PoseStamped()
        end.header.frame_id = "map"
        end.pose.position.x, end.pose.position.y, end.pose.orientation.w = 1.0, 1.0, 1.0
        resp = make_plan(start, end, 0.0)
        self.assertGreater(len(resp.plan.poses), 10)
        self.assertAlmostEqual(resp.plan.poses[-1].pose.position.x, 1.0, places=6)

    def run_obstacle(self):
        # thesis experiment 3: an obstacle not in the map, 1.3 m ahead on the straight line
        state, text = self.send_and_wait(goal(3.6, 1.0, 0.0), 100.0)
        self.assertEqual(state, GoalStatus.SUCCEEDED, text)
        self.assert_at(3.6, 1.0, 0.0)
        self.assertEqual(self.collisions, 0, "the robot touched the obstacle")

    def run_wall_goal(self):
        t0 = rospy.Time.now().to_sec()
        state, text = self.send_and_wait(goal(3.02, 1.0, 0.0), 20.0)
        self.assertEqual(state, GoalStatus.ABORTED)
        self.assertIn("lies in an obstacle", text)
        self.assertLess(rospy.Time.now().to_sec() - t0, 10.0)
        with self.lock:
            moving = [c for c in self.cmds if c[1] != 0.0 or c[2] != 0.0]
        self.assertEqual(moving, [], "the robot was commanded to move")
        self.assert_at(1.0, 1.0, 0.0, tol_xy=0.01, tol_yaw=0.01)
        # off the map
        state, text = self.send_and_wait(goal(20.0, 1.0, 0.0), 20.0)
        self.assertEqual(state, GoalStatus.ABORTED)
        self.assertIn("off the global costmap", text)

    def run_recovery(self):
        state, text = self.send_and_wait(goal(3.0, 2.0, 0.0), 100.0)
        self.assertEqual(state, GoalStatus.ABORTED)
        self.assertEqual(text, "Failed to find a valid plan. Even after executing recovery behaviors.")
        with self.lock:
            self.assertEqual(self.recoveries, ["conservative_reset", "rotate_recovery",
                                               "aggressive_reset", "rotate_recovery"])
            turning = [c for c in self.cmds if c[2] != 0.0]
        self.assertTrue(turning, "the rotate recovery did not turn")
        self.last_cmd_is_zero_after(0.5)
        self.assertEqual(self.collisions, 0)

    def run_cancel(self):
        self.client.send_goal(goal(4.2, 3.2, 0.0))
        deadline = rospy.Time.now() + rospy.Duration(40.0)
        while rospy.Time.now() < deadline:
            with self.lock:
                if self.cmds and self.cmds[-1][1] > 0.05:
                    break
            rospy.sleep(0.1)
        self.client.cancel_goal()
        self.assertTrue(self.client.wait_for_result(rospy.Duration(5.0)))
        self.assertEqual(self.client.get_state(), GoalStatus.PREEMPTED)
        self.last_cmd_is_zero_after(1.0)
        with self.lock:
            p1 = self.truth
        rospy.sleep(1.0)
        with self.lock:
            p2 = self.truth
        self.assertLess(math.hypot(p2[0] - p1[0], p2[1] - p1[1]), 0.01, "still moving after cancel")


if __name__ == "__main__":
    rostest.rosrun(PKG, "move_base_" + rospy.get_param("/move_base_test/scenario", "x"), MoveBaseTest)

"""Shared client side of the navigation fault tests (tests/faults_*.test on navigation.launch).

Records /rosout, ground truth, odometry, the commands to the base and amcl's pose; sends a
move_base goal; waits on conditions in wall time (the simulated clock may run slow on a loaded
machine). Imported by the check_faults_*.py scripts beside it (no ROS node of its own).
"""
import math
import sys
import threading
import time
import xmlrpc.client

import actionlib
import rosgraph
import rosnode
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Log
from diffbot_base.conversions import quaternion_to_yaw as yaw_of


class NavFaultClient:
    def __init__(self, name):
        rospy.init_node(name)
        self.lock = threading.RLock()
        self.logs = []            # rosgraph_msgs/Log
        self.truth = []           # (sim time, x, y, yaw)
        self.odom = []            # (sim time, x, y, yaw, v, omega)
        self.cmds = []            # (sim time, v, omega) sent to the base (cmd_vel)
        self.amcl = []            # (sim time, x, y, yaw)
        rospy.Subscriber("/rosout", Log, self._append(self.logs, lambda m: m), queue_size=500)
        rospy.Subscriber("base_pose_ground_truth", Odometry, self._append(self.truth, self._pose),
                         queue_size=50)
        rospy.Subscriber("odom", Odometry, self._append(
            self.odom, lambda m: self._pose(m) + (m.twist.twist.linear.x, m.twist.twist.angular.z)),
            queue_size=50)
        rospy.Subscriber("cmd_vel", Twist, self._append(
            self.cmds, lambda m: (rospy.get_time(), m.linear.x, m.angular.z)), queue_size=50)
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, self._append(self.amcl, self._pose),
                         queue_size=10)
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.client = actionlib.SimpleActionClient("move_base", MoveBaseAction)

    def _append(self, target, convert):
        def callback(msg):
            item = convert(msg)
            with self.lock:
                target.append(item)
        return callback

    @staticmethod
    def _pose(msg):
        p = msg.pose.pose
        return (msg.header.stamp.to_sec(), p.position.x, p.position.y, yaw_of(p.orientation))

    def say(self, fmt, *args):
        """Progress of the test: to rosout and to the test's stdout log."""
        rospy.loginfo(fmt, *args)
        sys.stdout.write("[%.1f wall, %.2f sim] %s\n" % (time.time(), rospy.get_time(), fmt % args))
        sys.stdout.flush()

    # waiting ---------------------------------------------------------------------------------
    def wait_for(self, predicate, timeout, what, test=None):
        """Wait (wall time) until predicate() is true; fail the test (or raise) on timeout."""
        deadline = time.monotonic() + timeout
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.05)
        message = f"timed out after {timeout:.0f} s waiting for {what}"
        self.say("%s", message)
        if test is not None:
            test.fail(message)
        raise AssertionError(message)

    def wait_ready(self, test, timeout=90.0):
        """The whole stack is up: ground truth, odom, amcl's pose and the move_base server."""
        self.wait_for(lambda: self.truth and self.odom, timeout, "ground truth and odom", test)
        test.assertTrue(self.client.wait_for_server(rospy.Duration(timeout)), "no move_base server")
        self.wait_for(lambda: self.tf_buffer.can_transform("map", "base_link", rospy.Time(0)),
                      timeout, "tf map -> base_link (amcl)", test)

    def sim_sleep(self, seconds, limit=60.0):
        """Sleep `seconds` of simulated time (bounded by `limit` s of wall time)."""
        end = rospy.get_time() + seconds
        deadline = time.monotonic() + limit
        while rospy.get_time() < end and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.05)

    # goals -----------------------------------------------------------------------------------
    def send_goal(self, x, y, yaw=0.0):
        goal = MoveBaseGoal()
        goal.target_pose.header.frame_id = "map"
        goal.target_pose.header.stamp = rospy.Time.now()
        goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = x, y
        goal.target_pose.pose.orientation.z = math.sin(yaw / 2.0)
        goal.target_pose.pose.orientation.w = math.cos(yaw / 2.0)
        self.client.send_goal(goal)

    def wait_goal(self, timeout):
        """Wait (wall time) for the goal to end; return its final GoalStatus code."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not rospy.is_shutdown():
            state = self.client.get_state()
            if state not in (GoalStatus.PENDING, GoalStatus.ACTIVE, GoalStatus.PREEMPTING,
                             GoalStatus.RECALLING):
                return state
            time.sleep(0.1)
        return self.client.get_state()

    # what happened ---------------------------------------------------------------------------
    def truth_now(self):
        with self.lock:
            return self.truth[-1]

    def travelled(self, since):
        """Ground-truth distance between the first pose at/after `since` (sim time) and now."""
        with self.lock:
            after = [t for t in self.truth if t[0] >= since]
        if len(after) < 2:
            return 0.0
        return math.hypot(after[-1][1] - after[0][1], after[-1][2] - after[0][2])

    def log_lines(self, node=None, text="", since_wall=None, level=None):
        with self.lock:
            logs = list(self.logs)
        return [m for m in logs if (node is None or m.name.lstrip("/") == node.lstrip("/"))
                and text in m.msg and (level is None or m.level >= level)]

    def has_log(self, node, text, level=None):
        return bool(self.log_lines(node, text, level=level))


def node_pid(name):
    """The process id of a running ROS node (a respawned node gets a new one), None if gone."""
    try:
        uri = rosnode.get_api_uri(rosgraph.Master("/faults"), name, skip_cache=True)
        if not uri:
            return None
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/faults")
        return pid if code == 1 else None
    except (OSError, xmlrpc.client.Error, rosnode.ROSNodeIOException):
        return None


def alive(name):
    return rosnode.rosnode_ping(name, max_count=1)

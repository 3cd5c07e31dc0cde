"""Shared probe of the sensing fault tests (faults_scan_silent, faults_nan_scan, faults_wall_goal,
faults_obstacle_drop): navigation.launch sim:=true in maps/test_room, watched from outside.

What it records: the ground truth (base_pose_ground_truth), every cmd_vel the base receives,
/rosout, sim/collision and collision_monitor/state. What it does: move_base action goals, and
freezing/thawing a node's process (SIGSTOP/SIGCONT through the pid the node reports to the
master), which is how a sensor driver that hangs looks to the rest of the graph.
Timeouts are wall-clock and generous (a loaded 2-core machine runs the simulator slower).
"""
import math
import os
import signal
import threading
import time
import xmlrpc.client

import actionlib
import rosgraph
import rosnode
import rospy
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String
from diffbot_base.conversions import quaternion_to_yaw as yaw_of

FOOTPRINT = [(-0.15, -0.125), (-0.15, 0.125), (0.15, 0.125), (0.15, -0.125)]   # the thesis robot
STATE_NAMES = {v: k for k, v in GoalStatus.__dict__.items() if k.isupper() and isinstance(v, int)}


class NavProbe:
    def __init__(self, name):
        rospy.init_node(name)
        self.lock = threading.Lock()
        self.truth = None               # (x, y, yaw, v, omega)
        self.truth_log = []             # (wall time, x, y, yaw)
        self.cmds = []                  # (wall time, v, omega) on cmd_vel (what the base gets)
        self.logs = []
        self.collisions = []
        self.monitor_states = []        # (wall time, state)
        self.last_scan = None
        self.scans = 0
        rospy.Subscriber("base_pose_ground_truth", Odometry, self.on_truth, queue_size=20)
        rospy.Subscriber("cmd_vel", Twist, self.on_cmd, queue_size=100)
        self.log_sub = rospy.Subscriber("/rosout", Log, self.on_log, queue_size=500)
        rospy.Subscriber("sim/collision", Bool, self.on_collision, queue_size=10)
        rospy.Subscriber("collision_monitor/state", String, self.on_state, queue_size=10)
        rospy.Subscriber("scan", LaserScan, self.on_scan, queue_size=5)
        self.client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        self.frozen = []

    # recorders ----------------------------------------------------------------------------------
    def on_truth(self, msg):
        p, t = msg.pose.pose, msg.twist.twist
        with self.lock:
            self.truth = (p.position.x, p.position.y, yaw_of(p.orientation), t.linear.x, t.angular.z)
            self.truth_log.append((time.time(), p.position.x, p.position.y, yaw_of(p.orientation)))

    def on_cmd(self, msg):
        with self.lock:
            self.cmds.append((time.time(), msg.linear.x, msg.angular.z))

    def on_log(self, msg):
        with self.lock:
            self.logs.append(msg)

    def on_collision(self, msg):
        with self.lock:
            self.collisions.append(msg.data)

    def on_scan(self, msg):
        with self.lock:
            self.scans += 1
            self.last_scan = msg

    def on_state(self, msg):
        with self.lock:
            self.monitor_states.append((time.time(), msg.data))

    # queries ------------------------------------------------------------------------------------
    def wait_for(self, condition, timeout):
        """Poll ``condition()`` until true or ``timeout`` wall seconds pass; returns its last value."""
        end = time.time() + timeout
        while True:
            value = condition()
            if value or time.time() > end or rospy.is_shutdown():
                return value
            time.sleep(0.05)

    def pose(self):
        with self.lock:
            return self.truth

    def monitor_state(self):
        with self.lock:
            return self.monitor_states[-1][1] if self.monitor_states else None

    def log_lines(self, node=None, text="", levels=None):
        with self.lock:
            logs = list(self.logs)
        return [m for m in logs if (node is None or m.name == node) and text in m.msg
                and (levels is None or m.level in levels)]

    def cmds_since(self, t0):
        with self.lock:
            return [c for c in self.cmds if c[0] >= t0]

    def moved_since(self, t0):
        """Largest distance [m] of the ground truth from where it was at wall time t0."""
        with self.lock:
            rows = [r for r in self.truth_log if r[0] >= t0]
        if not rows:
            return 0.0
        return max(math.hypot(r[1] - rows[0][1], r[2] - rows[0][2]) for r in rows)

    def collided(self):
        with self.lock:
            return any(self.collisions)

    def alive(self, node):
        return rosnode.rosnode_ping(node, max_count=1)

    # set-up -------------------------------------------------------------------------------------
    def wait_ready(self, timeout=120.0):
        """move_base up, amcl localised, scans flowing through the collision monitor."""
        assert self.client.wait_for_server(rospy.Duration(timeout)), "no move_base action server"
        assert self.wait_for(lambda: self.truth is not None, timeout), "no ground truth"
        assert self.wait_for(lambda: self.last_scan is not None, timeout), "no scan"
        assert self.wait_for(lambda: self.log_sub.get_num_connections() > 0, 30.0)
        # the global costmap has the map once its (latched) costmap shows the walls; move_base's
        # log line says so too, but it can come before this node's /rosout subscription
        walls = {}
        sub = rospy.Subscriber("move_base/global_costmap/costmap", OccupancyGrid,
                               lambda m: walls.update(seen=100 in m.data), queue_size=1)
        assert self.wait_for(lambda: walls.get("seen") or self.log_lines("/move_base", "global_costmap: received"),
                             timeout), "move_base's global costmap never got the map"
        sub.unregister()
        time.sleep(2.0)     # first scans into the costmaps

    # goals --------------------------------------------------------------------------------------
    @staticmethod
    def goal(x, y, yaw=0.0, frame="map"):
        g = MoveBaseGoal()
        g.target_pose.header.frame_id = frame
        g.target_pose.header.stamp = rospy.Time.now()
        g.target_pose.pose.position.x, g.target_pose.pose.position.y = x, y
        g.target_pose.pose.orientation.z = math.sin(yaw / 2)
        g.target_pose.pose.orientation.w = math.cos(yaw / 2)
        return g

    def send(self, x, y, yaw=0.0):
        self.client.send_goal(self.goal(x, y, yaw))

    def freeze_mid_goal(self, test, goal, node):
        """Send ``goal``, wait until the robot has moved 0.25 m, freeze ``node``; the wall time
        of the fault."""
        self.wait_ready()
        t0 = time.time()
        self.send(*goal)
        test.assertTrue(self.wait_for(lambda: self.moved_since(t0) > 0.25, 120.0), "the robot never moved")
        self.freeze(node)
        return time.time()

    def assert_stops(self, test, why=""):
        """The robot comes to rest within 30 s; the wall time it did."""
        test.assertTrue(self.wait_for(lambda: abs(self.pose()[3]) < 0.005 and abs(self.pose()[4]) < 0.01, 30.0),
                        f"the robot still moves{why}: {self.pose()}")
        return time.time()

    def wait_result(self, timeout):
        """(state name, result text) of the current goal, ('TIMEOUT', '') after ``timeout`` wall s."""
        end = time.time() + timeout
        while time.time() < end and not rospy.is_shutdown():
            if self.client.get_state() not in (GoalStatus.PENDING, GoalStatus.ACTIVE):
                break
            time.sleep(0.05)
        else:
            return "TIMEOUT", ""
        return STATE_NAMES.get(self.client.get_state(), "?"), self.client.get_goal_status_text()

    # fault injection ----------------------------------------------------------------------------
    @staticmethod
    def node_pid(node):
        api = rosnode.get_api_uri(rosgraph.Master(rospy.get_name()), node)
        code, msg, pid = xmlrpc.client.ServerProxy(api).getPid(rospy.get_name())
        assert code == 1, f"{node}: getPid failed: {msg}"
        return int(pid)

    def freeze(self, node):
        """SIGSTOP the node's process: it keeps its connections but publishes nothing."""
        pid = self.node_pid(node)
        os.kill(pid, signal.SIGSTOP)
        self.frozen.append(pid)
        return pid

    def thaw_all(self):
        while self.frozen:
            try:
                os.kill(self.frozen.pop(), signal.SIGCONT)
            except ProcessLookupError:
                pass

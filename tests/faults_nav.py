"""The client side of every fault test on navigation.launch (tests/faults_*.test, tests/manual/kidnap.test).

:class:`NavProbe` watches the navigation graph from outside: it records /rosout, the ground truth
(base_pose_ground_truth), odometry, every cmd_vel the base receives, amcl's pose, sim/collision,
collision_monitor/state and the scans; it sends move_base goals and waits on conditions; it
freezes and thaws a node's process (SIGSTOP/SIGCONT through the pid the node reports to the
master), which is how a hung driver or controller looks to the rest of the graph. Imported by the
check_*.py scripts beside it (no ROS node of its own).

The one real difference between the checks is the clock of their records: ``clock="sim"`` stamps
rows with simulated time (message stamps; for checks that measure simulated durations, e.g. of a
tf stall), ``clock="wall"`` with wall time (for checks that time the graph's reactions as a
watcher would). Waiting is always in wall time, with generous timeouts: a loaded 2-core machine
runs the simulator slower.
"""
import math
import os
import signal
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
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion

FOOTPRINT = [(-0.15, -0.125), (-0.15, 0.125), (0.15, 0.125), (0.15, -0.125)]   # the thesis robot
STATE_NAMES = {v: k for k, v in GoalStatus.__dict__.items() if k.isupper() and isinstance(v, int)}
RUNNING = (GoalStatus.PENDING, GoalStatus.ACTIVE, GoalStatus.PREEMPTING, GoalStatus.RECALLING)
LEVELS = (Log.DEBUG, Log.INFO, Log.WARN, Log.ERROR, Log.FATAL)


class NavProbe:
    def __init__(self, name, *, clock):
        if clock not in ("sim", "wall"):
            raise ValueError(f"clock must be 'sim' or 'wall', not {clock!r}")
        rospy.init_node(name)
        self.now = rospy.get_time if clock == "sim" else time.time
        self.stamp = (lambda msg: msg.header.stamp.to_sec()) if clock == "sim" else (lambda msg: time.time())
        self.lock = threading.RLock()
        self.logs = []            # rosgraph_msgs/Log
        self.truth = []           # (t, x, y, yaw, v, omega) ground truth
        self.odom = []            # (t, x, y, yaw, v, omega)
        self.cmds = []            # (t, v, omega) sent to the base (cmd_vel)
        self.amcl = []            # (t, x, y, yaw)
        self.collisions = []      # sim/collision
        self.monitor_states = []  # (t, state) of the collision monitor
        self.last_scan = None
        self.scans = 0
        self.frozen = []          # pids stopped by freeze()
        self.log_sub = rospy.Subscriber("/rosout", Log, self._append(self.logs, lambda m: m), queue_size=500)
        rospy.Subscriber("base_pose_ground_truth", Odometry, self._append(self.truth, self._moving_pose),
                         queue_size=50)
        rospy.Subscriber("odom", Odometry, self._append(self.odom, self._moving_pose), queue_size=50)
        rospy.Subscriber("cmd_vel", Twist, self._append(
            self.cmds, lambda m: (self.now(), m.linear.x, m.angular.z)), queue_size=100)
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, self._append(self.amcl, self._pose),
                         queue_size=10)
        rospy.Subscriber("sim/collision", Bool, self._append(self.collisions, lambda m: m.data),
                         queue_size=10)
        rospy.Subscriber("collision_monitor/state", String, self._append(
            self.monitor_states, lambda m: (self.now(), m.data)), queue_size=10)
        rospy.Subscriber("scan", LaserScan, self._on_scan, queue_size=5)
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.client = actionlib.SimpleActionClient("move_base", MoveBaseAction)

    # recorders ----------------------------------------------------------------------------------
    def _append(self, target, convert):
        def callback(msg):
            item = convert(msg)
            with self.lock:
                target.append(item)
        return callback

    def _pose(self, msg):
        p = msg.pose.pose
        return (self.stamp(msg), p.position.x, p.position.y, quaternion_to_yaw(p.orientation))

    def _moving_pose(self, msg):
        return self._pose(msg) + (msg.twist.twist.linear.x, msg.twist.twist.angular.z)

    def _on_scan(self, msg):
        with self.lock:
            self.scans += 1
            self.last_scan = msg

    def say(self, fmt, *args):
        """Progress of the test: to rosout and to the test's stdout log."""
        rospy.loginfo(fmt, *args)
        sys.stdout.write("[%.1f wall, %.2f sim] %s\n" % (time.time(), rospy.get_time(), fmt % args))
        sys.stdout.flush()

    # waiting ------------------------------------------------------------------------------------
    def wait_for(self, predicate, timeout, what=None, test=None):
        """Poll ``predicate()`` (under the lock) until it is true or ``timeout`` wall seconds pass;
        return its last value. If ``what`` names the awaited thing, a timeout fails ``test`` (or
        raises AssertionError) with a message that says what was awaited."""
        deadline = time.monotonic() + timeout
        while True:
            with self.lock:
                value = predicate()
            if value or time.monotonic() > deadline or rospy.is_shutdown():
                break
            time.sleep(0.05)
        if not value and what is not None:
            self.fail(test, f"timed out after {timeout:.0f} s waiting for {what}")
        return value

    def fail(self, test, message):
        """Fail ``test`` (AssertionError without one), saying why in the test's log first."""
        self.say("%s", message)
        if test is not None:
            test.fail(message)
        raise AssertionError(message)

    def wait_ready(self, test=None, timeout=120.0):
        """The whole stack is up: the move_base server, ground truth, odom and scans, amcl's
        map -> base_link, /rosout heard, and move_base's global costmap holding the map."""
        if not self.client.wait_for_server(rospy.Duration(timeout)):
            self.fail(test, "no move_base action server")
        self.wait_for(lambda: self.truth and self.odom, timeout, "ground truth and odom", test)
        self.wait_for(lambda: self.last_scan is not None, timeout, "a scan", test)
        self.wait_for(lambda: self.tf_buffer.can_transform("map", "base_link", rospy.Time(0)),
                      timeout, "tf map -> base_link (amcl)", test)
        self.wait_for(lambda: self.log_sub.get_num_connections() > 0, 30.0, "a /rosout connection", test)
        # the global costmap has the map once its (latched) costmap shows the walls; move_base's
        # log line says so too, but it can come before this node's /rosout subscription
        walls = {}
        sub = rospy.Subscriber("move_base/global_costmap/costmap", OccupancyGrid,
                               lambda m: walls.update(seen=100 in m.data), queue_size=1)
        self.wait_for(lambda: walls.get("seen") or self.log_lines("/move_base", "global_costmap: received"),
                      timeout, "the map in move_base's global costmap", test)
        sub.unregister()
        time.sleep(2.0)     # first scans into the costmaps

    def sim_sleep(self, seconds, limit=60.0):
        """Sleep ``seconds`` of simulated time (bounded by ``limit`` s of wall time)."""
        end = rospy.get_time() + seconds
        deadline = time.monotonic() + limit
        while rospy.get_time() < end and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.05)

    # goals --------------------------------------------------------------------------------------
    def send_goal(self, x, y, yaw=0.0):
        goal = MoveBaseGoal()
        goal.target_pose.header.frame_id = "map"
        goal.target_pose.header.stamp = rospy.Time.now()
        goal.target_pose.pose.position.x, goal.target_pose.pose.position.y = x, y
        goal.target_pose.pose.orientation = yaw_to_quaternion(yaw)
        self.client.send_goal(goal)

    def _wait_goal_end(self, timeout):
        """Wait (wall time) for the goal to end; whether it did."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not rospy.is_shutdown():
            if self.client.get_state() not in RUNNING:
                return True
            time.sleep(0.05)
        return self.client.get_state() not in RUNNING

    def wait_goal(self, timeout):
        """Wait (wall time) for the goal to end; its final GoalStatus code (the current one after
        ``timeout``)."""
        self._wait_goal_end(timeout)
        return self.client.get_state()

    def wait_result(self, timeout):
        """(state name, result text) of the current goal, ('TIMEOUT', '') after ``timeout`` wall s."""
        if not self._wait_goal_end(timeout):
            return "TIMEOUT", ""
        return STATE_NAMES.get(self.client.get_state(), "?"), self.client.get_goal_status_text()

    # what happened ------------------------------------------------------------------------------
    def truth_now(self):
        """The latest ground-truth row (t, x, y, yaw, v, omega)."""
        with self.lock:
            return self.truth[-1]

    def pose(self):
        """The latest ground truth (x, y, yaw, v, omega), None before the first."""
        with self.lock:
            return self.truth[-1][1:] if self.truth else None

    def travelled(self, since):
        """Ground-truth distance between the first pose at/after ``since`` and the latest."""
        with self.lock:
            after = [t for t in self.truth if t[0] >= since]
        if len(after) < 2:
            return 0.0
        return math.hypot(after[-1][1] - after[0][1], after[-1][2] - after[0][2])

    def moved_since(self, t0):
        """Largest distance [m] of the ground truth from where it was at ``t0``."""
        with self.lock:
            rows = [r for r in self.truth if r[0] >= t0]
        if not rows:
            return 0.0
        return max(math.hypot(r[1] - rows[0][1], r[2] - rows[0][2]) for r in rows)

    def cmds_since(self, t0):
        with self.lock:
            return [c for c in self.cmds if c[0] >= t0]

    def monitor_state(self):
        with self.lock:
            return self.monitor_states[-1][1] if self.monitor_states else None

    def collided(self):
        with self.lock:
            return any(self.collisions)

    def log_lines(self, node=None, text="", levels=None):
        """/rosout lines of ``node`` (None: any; a leading slash is optional) containing ``text``,
        at one of ``levels`` (None: any)."""
        with self.lock:
            logs = list(self.logs)
        return [m for m in logs if (node is None or m.name.lstrip("/") == node.lstrip("/"))
                and text in m.msg and (levels is None or m.level in levels)]

    def has_log(self, node, text, level=None):
        """Whether ``node`` logged a line containing ``text`` at ``level`` or above."""
        levels = None if level is None else tuple(v for v in LEVELS if v >= level)
        return bool(self.log_lines(node, text, levels))

    # set pieces of the sensing faults -----------------------------------------------------------
    def freeze_mid_goal(self, test, goal, node):
        """Send ``goal``, wait until the robot has moved 0.25 m, freeze ``node``; the time of the
        fault."""
        self.wait_ready(test)
        t0 = self.now()
        self.send_goal(*goal)
        test.assertTrue(self.wait_for(lambda: self.moved_since(t0) > 0.25, 120.0), "the robot never moved")
        self.freeze(node)
        return self.now()

    def assert_stops(self, test, why=""):
        """The robot comes to rest within 30 s; the time it did."""
        test.assertTrue(self.wait_for(lambda: abs(self.pose()[3]) < 0.005 and abs(self.pose()[4]) < 0.01, 30.0),
                        f"the robot still moves{why}: {self.pose()}")
        return self.now()

    # fault injection ----------------------------------------------------------------------------
    def freeze(self, node):
        """SIGSTOP the node's process: it keeps its connections but publishes nothing; the pid."""
        pid = node_pid(node)
        assert pid is not None, f"{node}: no pid from the master"
        os.kill(pid, signal.SIGSTOP)
        self.frozen.append(pid)
        return pid

    def thaw_all(self):
        """SIGCONT every process freeze() stopped."""
        while self.frozen:
            try:
                os.kill(self.frozen.pop(), signal.SIGCONT)
            except ProcessLookupError:
                pass


def node_pid(name):
    """The process id of a running ROS node (a respawned node gets a new one), None if gone."""
    try:
        uri = rosnode.get_api_uri(rosgraph.Master("/faults"), name, skip_cache=True)
        if not uri:
            return None
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/faults")
        return int(pid) if code == 1 else None
    except (OSError, xmlrpc.client.Error, rosnode.ROSNodeIOException):
        return None


def alive(name):
    return rosnode.rosnode_ping(name, max_count=1)

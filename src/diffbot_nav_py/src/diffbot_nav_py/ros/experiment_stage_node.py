"""``experiment_stage``: drives one stage of the thesis experiments inside a running simulation
and records what the report needs (SPEC §7). Launched, required, by experiment_*.launch; the
runner (``thesis_experiments``) starts one launch per stage and writes the report at the end.

Private parameters:
- ``~stage``: ``mapping`` (wait for the scripted operator's tour, save the map with map_saver),
  ``navigation`` (global localisation by the auto_localizer, the goals, the unknown
  obstacle) or ``soak`` (random goals for ``~duration`` s on ``~world_map``, node CPU and memory
  at start and end);
- ``~output``: JSON file the recording is written to;
- mapping: ``~map_name`` (map_saver -f), ``~tour_timeout`` [s];
- navigation: ``~map_in_world`` [x, y, yaw] (the saved map's frame in the world: the SLAM map
  starts where the robot started), ``~goals`` (list of {name, x, y, yaw} in the world),
  ``~obstacle_goal`` ({name, x, y, yaw}, or empty), ``~obstacle_ahead`` [m] (1.2),
  ``~obstacle_radius`` [m] (0.2), ``~obstacle_after`` [m] (0.3), ``~obstacle_bearing`` [deg] (20),
  ``~goal_timeout`` [s], ``~plan_topic``,
  ``~localize``: ``auto`` (the auto_localizer node's ``localize`` service: it turns, searches the
  map, drives legs while ambiguous and hands the place to amcl; this stage only records) or
  ``initial_pose`` (trust amcl's initial_pose_*: the robot starts where amcl.yaml says),
  ``~localize_attempts`` (2: call ``localize`` again after a refusal, from where the robot is then);
Times are ROS (simulated) seconds; all progress goes to the log.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import threading
import time
import xmlrpc.client

import actionlib
import numpy as np
import rosgraph
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseArray
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion

from ..evaluation import compose, interpolate_poses, invert, path_length

STATUS_NAMES = {GoalStatus.SUCCEEDED: "reached", GoalStatus.ABORTED: "aborted", GoalStatus.REJECTED: "rejected",
                GoalStatus.PREEMPTED: "preempted", GoalStatus.RECALLED: "recalled", GoalStatus.LOST: "lost"}


def node_stats() -> dict:
    """{node: (CPU seconds used so far, resident memory [MiB])} of every node known to the master."""
    master = rosgraph.Master("/experiment_stage")
    out = {}
    try:
        nodes = set()
        for group in master.getSystemState():
            for _, names in group:
                nodes.update(names)
    except Exception:          # the master is going away: nothing to measure
        return out
    tick = os.sysconf("SC_CLK_TCK")
    for name in sorted(nodes):
        try:
            uri = master.lookupNode(name)
            _, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/experiment_stage")
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            rss_pages = int(fields[21])
            out[name] = ((int(fields[11]) + int(fields[12])) / tick,
                         rss_pages * os.sysconf("SC_PAGE_SIZE") / 2 ** 20)
        except Exception:
            continue
    return out


class ExperimentStage:
    def __init__(self) -> None:
        self.stage = rospy.get_param("~stage")
        self.output = rospy.get_param("~output")
        self.lock = threading.Lock()
        self.truth, self.odom, self.estimate = [], [], []
        self.collisions = 0
        self._colliding = False
        self.clouds = []                 # (t, particles)
        self.latest_cloud = None
        self.latest_plan = None
        self.result = {"stage": self.stage, "notes": []}
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        rospy.Subscriber("base_pose_ground_truth", Odometry, self.on_pose, callback_args=self.truth, queue_size=50)
        rospy.Subscriber("odom", Odometry, self.on_pose, callback_args=self.odom, queue_size=50)
        rospy.Subscriber("sim/collision", Bool, self.on_collision, queue_size=10)
        rospy.Subscriber("particlecloud", PoseArray, self.on_cloud, queue_size=1)
        rospy.Subscriber(rospy.get_param("~plan_topic", "move_base/NavfnROS/plan"), Path, self.on_plan, queue_size=1)
        self.wall_start = time.time()
        rospy.Timer(rospy.Duration(0.1), self.sample_estimate, reset=True)

    # recording -----------------------------------------------------------------------------
    def on_pose(self, msg: Odometry, rows: list) -> None:
        p = msg.pose.pose
        with self.lock:
            rows.append((msg.header.stamp.to_sec() or rospy.get_time(), p.position.x, p.position.y,
                         quaternion_to_yaw(p.orientation)))

    def on_collision(self, msg: Bool) -> None:
        if msg.data and not self._colliding:
            self.collisions += 1
            rospy.logwarn("experiment: COLLISION #%d with the world", self.collisions)
        self._colliding = msg.data

    def on_cloud(self, msg: PoseArray) -> None:
        pts = np.array([(p.position.x, p.position.y, quaternion_to_yaw(p.orientation)) for p in msg.poses])
        self.latest_cloud = (msg.header.stamp.to_sec() or rospy.get_time(), pts.reshape(-1, 3))

    def on_plan(self, msg: Path) -> None:
        self.latest_plan = np.array([(p.pose.position.x, p.pose.position.y) for p in msg.poses]).reshape(-1, 2)

    def sample_estimate(self, _event=None) -> None:
        try:
            t = self.tf_buffer.lookup_transform("map", "base_link", rospy.Time(0))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException):
            return
        with self.lock:
            stamp = t.header.stamp.to_sec()
            if self.estimate and self.estimate[-1][0] >= stamp:
                return
            self.estimate.append((stamp, t.transform.translation.x, t.transform.translation.y,
                                  quaternion_to_yaw(t.transform.rotation)))

    def truth_now(self):
        with self.lock:
            return self.truth[-1][1:] if self.truth else None

    def wait_for(self, what: str, predicate, timeout: float, period: float = 0.5, progress=None) -> bool:
        deadline = rospy.get_time() + timeout
        last_log = rospy.get_time()
        while not rospy.is_shutdown() and rospy.get_time() < deadline:
            if predicate():
                return True
            if progress is not None and rospy.get_time() - last_log >= 10.0:
                rospy.loginfo("experiment: %s", progress())
                last_log = rospy.get_time()
            rospy.sleep(period)
        if not rospy.is_shutdown():
            rospy.logwarn("experiment: gave up waiting for %s after %.0f s", what, timeout)
        return False

    def travelled(self) -> float:
        with self.lock:
            rows = np.array(self.truth)
        return path_length(rows[:, 1:]) if len(rows) else 0.0

    # stages ----------------------------------------------------------------------------------
    def run_mapping(self) -> None:
        done = {}
        rospy.Subscriber("scripted_operator/done", Bool, lambda m: done.update(value=m.data))
        t0 = rospy.get_time()
        self.wait_for("the ground truth", lambda: self.truth_now() is not None, 60.0)
        rospy.loginfo("experiment: mapping — the scripted operator drives the tour")
        finished = self.wait_for("the operator's tour", lambda: done.get("value") is True,
                                 float(rospy.get_param("~tour_timeout", 900.0)), progress=lambda: (
                                     f"mapping: {rospy.get_time() - t0:.0f} s, {self.travelled():.1f} m driven, "
                                     f"{self.collisions} collisions"))
        if not finished:
            self.result["notes"].append("the tour did not finish in time; the map was saved where it stood")
        rospy.sleep(2.0)   # let the SLAM node take the last scans into the map
        name = rospy.get_param("~map_name")
        rospy.loginfo("experiment: saving the map with map_saver -f %s", name)
        proc = subprocess.run(["rosrun", "diffbot_nav_py", "map_saver", "-f", name], timeout=120,
                              capture_output=True, text=True)
        self.result["map_saver_rc"] = proc.returncode
        if proc.returncode != 0:
            rospy.logerr("experiment: map_saver failed: %s", proc.stderr[-500:])
        self.result["map_yaml"] = name + ".yaml"
        self.result["duration"] = rospy.get_time() - t0

    @staticmethod
    def goal_message(goal: dict, map_in_world) -> MoveBaseGoal:
        """The move_base goal, in the saved map's frame, of a goal given in the world."""
        gx, gy, gyaw = compose(invert(map_in_world), [goal["x"], goal["y"], goal["yaw"]])
        msg = MoveBaseGoal()
        msg.target_pose.header.frame_id = "map"
        msg.target_pose.header.stamp = rospy.Time.now()
        msg.target_pose.pose.position.x, msg.target_pose.pose.position.y = float(gx), float(gy)
        msg.target_pose.pose.orientation = yaw_to_quaternion(float(gyaw))
        return msg

    def run_goal(self, client, goal: dict, map_in_world, during=None) -> dict:
        timeout = float(rospy.get_param("~goal_timeout", 400.0))
        with self.lock:
            start_index = len(self.truth)
        collisions0 = self.collisions
        t0 = rospy.get_time()
        rospy.loginfo("experiment: goal '%s' at (%.2f, %.2f, %.0f deg) in the world", goal["name"], goal["x"],
                      goal["y"], math.degrees(goal["yaw"]))
        self.latest_plan = None
        client.send_goal(self.goal_message(goal, map_in_world))
        extra = {}
        finished = False
        while not rospy.is_shutdown() and rospy.get_time() - t0 < timeout:
            if client.wait_for_result(rospy.Duration(0.5)):
                finished = True
                break
            if during is not None:
                extra.update(during() or {})
            truth = self.truth_now()
            if truth is not None:
                rospy.loginfo_throttle(10.0, "experiment: goal '%s': %.0f s, %.2f m to go", goal["name"],
                                       rospy.get_time() - t0, math.hypot(truth[0] - goal["x"], truth[1] - goal["y"]))
        if not finished:
            client.cancel_goal()
            status = "timeout"
        else:
            status = STATUS_NAMES.get(client.get_state(), "state %d" % client.get_state())
        with self.lock:
            rows = np.array(self.truth[start_index:]).reshape(-1, 4)
        end = rows[-1, 1:] if len(rows) else (float("nan"),) * 3
        outcome = {"name": goal["name"], "goal": [goal["x"], goal["y"], goal["yaw"]], "status": status,
                   "duration": rospy.get_time() - t0, "path_length": path_length(rows[:, 1:]) if len(rows) else 0.0,
                   "final_error": float(math.hypot(end[0] - goal["x"], end[1] - goal["y"])),
                   "collisions": self.collisions - collisions0, "note": ""}
        outcome.update(extra)
        rospy.loginfo("experiment: goal '%s': %s after %.1f s, %.2f m driven, %.2f m from the goal",
                      goal["name"], status, outcome["duration"], outcome["path_length"], outcome["final_error"])
        return outcome

    def estimate_error(self) -> str:
        """The latest map -> base_link against the ground truth at the same stamp (for the log: the
        simulator's truth is what the recording is for; nothing here drives by it)."""
        with self.lock:
            est = self.estimate[-1] if self.estimate else None
            rows = np.array(self.truth[-200:]).reshape(-1, 4)
        if est is None or len(rows) == 0:
            return "no estimate yet"
        truth = interpolate_poses(rows[:, 0], rows[:, 1:], np.array([est[0]]))[0]
        x, y, yaw = compose(self.result.get("map_in_world", [0.0, 0.0, 0.0]), est[1:])
        return "%.2f m / %.0f deg from the truth" % (math.hypot(x - truth[0], y - truth[1]),
                                                     abs(math.degrees(math.remainder(yaw - truth[2], 2 * math.pi))))

    def localize(self) -> None:
        """Global localisation by the auto_localizer node: its ``localize`` service turns, searches
        the map, drives legs while the place is ambiguous and hands the place to amcl as
        ``initialpose``, or refuses; this stage only calls it (``~localize_attempts`` times at most,
        each attempt from wherever the last one left the robot) and records what happened."""
        attempts = int(rospy.get_param("~localize_attempts", 2))
        rospy.wait_for_service("localize", 120.0)
        # amcl must hold the map before it can take the initial pose: wait for its first cloud
        self.wait_for("amcl's particle cloud", lambda: self.latest_cloud is not None, 120.0)
        if self.latest_cloud is not None:
            self.clouds.append(self.latest_cloud)
        call = rospy.ServiceProxy("localize", Trigger)
        t0 = rospy.get_time()
        messages = []
        for attempt in range(1, attempts + 1):
            rospy.loginfo("experiment: calling localize (attempt %d of %d)", attempt, attempts)
            try:
                answer = call()
            except rospy.ServiceException as err:
                messages.append(f"localize failed: {err}")
                rospy.logerr("experiment: %s", messages[-1])
                break
            messages.append(answer.message)
            if answer.success:
                self.result["convergence_time"] = rospy.get_time() - t0
                self.result["converged_stamp"] = rospy.get_time()
                break
            rospy.logwarn("experiment: localize refused: %s", answer.message)
        self.result["localize_messages"] = messages
        self.result["localize_attempts"] = len(messages)
        if self.result.get("convergence_time") is None:
            rospy.logwarn("experiment: not localised after %d attempt(s)", len(messages))
            return
        rospy.sleep(2.0)                    # amcl takes the pose and its first updates
        self.result["localize_error"] = self.estimate_error()
        rospy.loginfo("experiment: localised after %.1f s (%s): %s", self.result["convergence_time"],
                      self.result["localize_error"], messages[-1])
        if self.latest_cloud is not None:
            self.clouds.append(self.latest_cloud)

    def run_navigation(self) -> None:
        map_in_world = [float(v) for v in rospy.get_param("~map_in_world", [0.0, 0.0, 0.0])]
        self.result["map_in_world"] = map_in_world
        self.wait_for("the ground truth", lambda: self.truth_now() is not None, 60.0)
        client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        if not client.wait_for_server(rospy.Duration(120.0)):
            rospy.logerr("experiment: no move_base action server")
            self.result["notes"].append("move_base never came up")
            return
        if rospy.get_param("~localize", "auto") == "auto":
            self.localize()
        else:          # "initial_pose": amcl starts from its initial_pose_* (the robot's true start)
            rospy.loginfo("experiment: starting from amcl's initial pose (no global localisation)")
        goals = []
        for goal in rospy.get_param("~goals", []):
            goals.append(self.run_goal(client, goal, map_in_world))
        obstacle_goal = rospy.get_param("~obstacle_goal", {})
        if obstacle_goal:
            goals.append(self.run_obstacle(client, obstacle_goal, map_in_world))
        self.result["goals"] = goals

    def run_obstacle(self, client, goal: dict, map_in_world) -> dict:
        """Experiment 3: a person steps onto the plan ~1.2 m ahead of the moving robot (once it has
        driven ``~obstacle_after`` m towards the goal, at a point within ``~obstacle_bearing``
        degrees of its heading: in front of it, as the thesis's person did)."""
        ahead = float(rospy.get_param("~obstacle_ahead", 1.2))
        radius = float(rospy.get_param("~obstacle_radius", 0.2))
        min_driven = float(rospy.get_param("~obstacle_after", 0.3))
        max_bearing = math.radians(float(rospy.get_param("~obstacle_bearing", 20.0)))
        pub = rospy.Publisher("sim/obstacle", Marker, queue_size=1, latch=True)
        placed = {}

        with self.lock:
            start_index = len(self.truth)

        def place():
            if placed or self.latest_plan is None or len(self.latest_plan) < 2:
                return None
            with self.lock:
                driven = path_length(np.array(self.truth[start_index:]).reshape(-1, 4)[:, 1:])
            if driven < min_driven:
                return None               # the person steps in front of a robot under way
            plan = compose(map_in_world, np.column_stack([self.latest_plan, np.zeros(len(self.latest_plan))]))
            truth = self.truth_now()
            start = int(np.argmin(np.hypot(plan[:, 0] - truth[0], plan[:, 1] - truth[1])))
            seg = np.hypot(np.diff(plan[start:, 0]), np.diff(plan[start:, 1]))
            along = np.concatenate([[0.0], np.cumsum(seg)])
            if along[-1] < ahead + 0.8:
                return None               # too close to the goal for the experiment: wait for more plan
            i = start + int(np.searchsorted(along, ahead))
            x, y = float(plan[i, 0]), float(plan[i, 1])
            bearing = math.atan2(y - truth[1], x - truth[0]) - truth[2]
            if abs(math.atan2(math.sin(bearing), math.cos(bearing))) > max_bearing:
                return None               # in front of the robot, where its Kinect looks
            m = Marker()
            m.header.frame_id = "map"
            m.header.stamp = rospy.Time.now()
            m.ns, m.id, m.type, m.action = "person", 0, Marker.CYLINDER, Marker.ADD
            m.pose.position.x, m.pose.position.y = x, y
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = 2 * radius
            m.scale.z = 1.7
            pub.publish(m)
            placed.update(x=x, y=y, t=rospy.get_time())
            rospy.loginfo("experiment: a person steps onto the path at (%.2f, %.2f), %.1f m ahead of the robot",
                          x, y, ahead)
            return {"obstacle": [x, y, radius]}

        outcome = self.run_goal(client, goal, map_in_world, during=place)
        if placed:
            with self.lock:
                rows = np.array(self.truth).reshape(-1, 4)
            # from when the person stood there: earlier goals may have driven through that spot
            after = rows[rows[:, 0] >= placed["t"]]
            rows = after if len(after) else rows
            clearance = float(np.hypot(rows[:, 1] - placed["x"], rows[:, 2] - placed["y"]).min()) - radius
            outcome["note"] = f"obstacle placed; closest approach {clearance:.2f} m from its edge"
            outcome["obstacle_clearance"] = clearance
        else:
            outcome["note"] = "no plan seen: obstacle not placed"
        return outcome

    def run_soak(self) -> None:
        """Random goals in free space for ~duration [s] of simulated time (the soak benchmark)."""
        from ..grid import distance_field
        from ..mapio import load_map
        world = load_map(rospy.get_param("~world_map"))
        duration = float(rospy.get_param("~duration", 1800.0))
        rng = np.random.default_rng(int(rospy.get_param("~seed", 1)))
        clearance = distance_field(world.occupied | world.unknown, world.info.resolution)
        rows, cols = np.nonzero(clearance >= float(rospy.get_param("~goal_clearance", 0.45)))
        self.wait_for("the ground truth", lambda: self.truth_now() is not None, 60.0)
        client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        if not client.wait_for_server(rospy.Duration(120.0)):
            self.result["notes"].append("move_base never came up")
            return
        rospy.sleep(5.0)
        self.result["stats_start"] = node_stats()
        t0 = rospy.get_time()
        goals = []
        samples = self.result["stats_samples"] = [(0.0, self.result["stats_start"])]
        while not rospy.is_shutdown() and rospy.get_time() - t0 < duration:
            i = rng.integers(len(rows))
            x, y = world.info.cell_to_world(cols[i], rows[i])
            goal = {"name": f"random {len(goals) + 1}", "x": float(x), "y": float(y),
                    "yaw": float(rng.uniform(-math.pi, math.pi))}
            goals.append(self.run_goal(client, goal, (0.0, 0.0, 0.0)))
            samples.append((rospy.get_time() - t0, node_stats()))   # memory over time
            rospy.loginfo("experiment: soak: %.0f of %.0f s, %d goals, %d reached, %d collisions",
                          rospy.get_time() - t0, duration, len(goals),
                          sum(g["status"] == "reached" for g in goals), self.collisions)
        self.result["goals"] = goals
        self.result["stats_end"] = node_stats()
        self.result["duration"] = rospy.get_time() - t0

    def finish(self) -> None:
        stats = node_stats()
        with self.lock:
            self.result.update(truth=self.truth, odom=self.odom, estimate=self.estimate, collisions=self.collisions,
                               clouds=[(t, c.tolist()) for t, c in self.clouds],
                               cpu={k: (v[0], time.time() - self.wall_start) for k, v in stats.items()})
        os.makedirs(os.path.dirname(os.path.abspath(self.output)), exist_ok=True)
        with open(self.output, "w") as f:
            json.dump(self.result, f)
        rospy.loginfo("experiment: %s stage recorded in %s", self.stage, self.output)


def main() -> None:
    rospy.init_node("experiment_stage")
    stage = ExperimentStage()
    try:
        if stage.stage == "mapping":
            stage.run_mapping()
        elif stage.stage == "navigation":
            stage.run_navigation()
        elif stage.stage == "soak":
            stage.run_soak()
        else:
            rospy.logerr("experiment_stage: unknown ~stage '%s'", stage.stage)
    except rospy.ROSInterruptException:
        pass
    finally:
        stage.finish()

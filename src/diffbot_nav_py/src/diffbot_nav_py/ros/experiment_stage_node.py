"""``experiment_stage``: drives one stage of the thesis experiments inside a running simulation
and records what the report needs (the thesis's experiments 1-3). Launched, required, by experiment_*.launch; the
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
- soak: ``~world_map`` (the map yaml the random goals are drawn on), ``~duration`` [s] (1800),
  ``~seed`` (1), ``~goal_clearance`` [m] (0.45: goals this far from obstacles and unknown),
  ``~localize`` as for navigation (``auto``: localise by the service before the first goal);
Times are ROS (simulated) seconds; all progress goes to the log. The parameters are
:class:`~diffbot_nav_py.experiments.stage.StageConfig`; each stage is one class here
(:class:`MappingStage`, :class:`NavigationStage`, :class:`SoakStage`) on what they share
(:class:`Stage`: the recording; :class:`GoalStage`: move_base goals).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import threading
import time
import xmlrpc.client
from typing import Dict, Optional, Type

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
from diffbot_base.geometry import compose, inverse, transform_points, wrap_angle
from diffbot_base.ros import load_config
from diffbot_base.ros.tf import TF_ERRORS, transform_to_pose2d

from ..evaluation import interpolate_poses, path_length
from ..experiments.stage import StageConfig, closest_approach, obstacle_spot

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


class Stage:
    """What every stage records (ground truth, odometry, the map -> base_link estimate, contacts
    with the world, amcl's cloud and the latest plan) and the recording it writes at the end."""

    def __init__(self, config: StageConfig) -> None:
        self.config = config
        self.stage = config.stage
        self.output = config.output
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
        rospy.Subscriber(config.plan_topic, Path, self.on_plan, queue_size=1)
        self.wall_start = time.time()
        rospy.Timer(rospy.Duration(0.1), self.sample_estimate, reset=True)

    def run(self) -> None:
        raise NotImplementedError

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
        except TF_ERRORS:
            return
        with self.lock:
            stamp = t.header.stamp.to_sec()
            if self.estimate and self.estimate[-1][0] >= stamp:
                return
            self.estimate.append((stamp, *transform_to_pose2d(t)))

    def truth_now(self):
        with self.lock:
            return self.truth[-1][1:] if self.truth else None

    def truth_since(self, start_index: int) -> np.ndarray:
        """Ground-truth rows (t, x, y, yaw) recorded since row ``start_index``."""
        with self.lock:
            return np.array(self.truth[start_index:]).reshape(-1, 4)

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

    def wait_for_truth(self) -> bool:
        return self.wait_for("the ground truth", lambda: self.truth_now() is not None, 60.0)

    def travelled(self) -> float:
        rows = self.truth_since(0)
        return path_length(rows[:, 1:]) if len(rows) else 0.0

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


class MappingStage(Stage):
    """Experiment 1: wait for the scripted operator's tour, save the map with map_saver."""

    def run(self) -> None:
        done = {}
        rospy.Subscriber("scripted_operator/done", Bool, lambda m: done.update(value=m.data))
        t0 = rospy.get_time()
        self.wait_for_truth()
        rospy.loginfo("experiment: mapping — the scripted operator drives the tour")
        finished = self.wait_for("the operator's tour", lambda: done.get("value") is True,
                                 self.config.tour_timeout, progress=lambda: (
                                     f"mapping: {rospy.get_time() - t0:.0f} s, {self.travelled():.1f} m driven, "
                                     f"{self.collisions} collisions"))
        if not finished:
            self.result["notes"].append("the tour did not finish in time; the map was saved where it stood")
        rospy.sleep(2.0)   # let the SLAM node take the last scans into the map
        name = self.config.map_name
        rospy.loginfo("experiment: saving the map with map_saver -f %s", name)
        proc = subprocess.run(["rosrun", "diffbot_nav_py", "map_saver", "-f", name], timeout=120,
                              capture_output=True, text=True)
        self.result["map_saver_rc"] = proc.returncode
        if proc.returncode != 0:
            rospy.logerr("experiment: map_saver failed: %s", proc.stderr[-500:])
        self.result["map_yaml"] = name + ".yaml"
        self.result["duration"] = rospy.get_time() - t0


class GoalStage(Stage):
    """A stage that sends move_base goals given in the world and records how each went."""

    def move_base(self) -> Optional[actionlib.SimpleActionClient]:
        """The move_base action client once the ground truth and the server are there (None and
        a note when move_base never comes up)."""
        self.wait_for_truth()
        client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        if client.wait_for_server(rospy.Duration(120.0)):
            return client
        self.result["notes"].append("move_base never came up")
        return None

    @staticmethod
    def goal_message(goal: dict, map_in_world) -> MoveBaseGoal:
        """The move_base goal, in the saved map's frame, of a goal given in the world."""
        gx, gy, gyaw = compose(inverse(map_in_world), [goal["x"], goal["y"], goal["yaw"]])
        msg = MoveBaseGoal()
        msg.target_pose.header.frame_id = "map"
        msg.target_pose.header.stamp = rospy.Time.now()
        msg.target_pose.pose.position.x, msg.target_pose.pose.position.y = float(gx), float(gy)
        msg.target_pose.pose.orientation = yaw_to_quaternion(float(gyaw))
        return msg

    def estimate_error(self):
        """(distance [m], heading error [deg]) of the latest map -> base_link against the ground
        truth at the same stamp, or None without an estimate (for the record: the simulator's truth
        is what the recording is for; nothing here drives by it)."""
        with self.lock:
            est = self.estimate[-1] if self.estimate else None
            rows = np.array(self.truth[-200:]).reshape(-1, 4)
        if est is None or len(rows) == 0:
            return None
        truth = interpolate_poses(rows[:, 0], rows[:, 1:], np.array([est[0]]))[0]
        x, y, yaw = compose(self.result.get("map_in_world", [0.0, 0.0, 0.0]), est[1:])
        return math.hypot(x - truth[0], y - truth[1]), abs(math.degrees(wrap_angle(yaw - truth[2])))

    def localize(self) -> None:
        """Global localisation by the auto_localizer node: its ``localize`` service turns, searches
        the map, drives legs while the place is ambiguous and hands the place to amcl as
        ``initialpose``, or refuses; this stage only calls it (``~localize_attempts`` times at most,
        each attempt from wherever the last one left the robot) and records what happened."""
        attempts = self.config.localize_attempts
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
        error = self.estimate_error()
        if error is None:
            self.result["localize_error"] = "no estimate yet"
        else:
            self.result["localize_error"] = "%.2f m / %.0f deg from the truth" % error
            self.result["localize_error_m"], self.result["localize_error_deg"] = error
        rospy.loginfo("experiment: localised after %.1f s (%s): %s", self.result["convergence_time"],
                      self.result["localize_error"], messages[-1])
        if self.latest_cloud is not None:
            self.clouds.append(self.latest_cloud)

    def run_goal(self, client, goal: dict, map_in_world, during=None) -> dict:
        timeout = self.config.goal_timeout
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
        rows = self.truth_since(start_index)
        end = rows[-1, 1:] if len(rows) else (float("nan"),) * 3
        outcome = {"name": goal["name"], "goal": [goal["x"], goal["y"], goal["yaw"]], "status": status,
                   "duration": rospy.get_time() - t0, "path_length": path_length(rows[:, 1:]) if len(rows) else 0.0,
                   "final_error": float(math.hypot(end[0] - goal["x"], end[1] - goal["y"])),
                   "collisions": self.collisions - collisions0, "note": ""}
        outcome.update(extra)
        rospy.loginfo("experiment: goal '%s': %s after %.1f s, %.2f m driven, %.2f m from the goal",
                      goal["name"], status, outcome["duration"], outcome["path_length"], outcome["final_error"])
        return outcome


class NavigationStage(GoalStage):
    """Experiments 2 and 3: global localisation by the auto_localizer, the goals, then the goal
    on whose way a person steps onto the path."""

    def run(self) -> None:
        map_in_world = list(self.config.map_in_world)
        self.result["map_in_world"] = map_in_world
        client = self.move_base()
        if client is None:
            rospy.logerr("experiment: no move_base action server")
            return
        if self.config.localize == "auto":
            self.localize()
        else:          # "initial_pose": amcl starts from its initial_pose_* (the robot's true start)
            rospy.loginfo("experiment: starting from amcl's initial pose (no global localisation)")
        goals = []
        for goal in self.config.goals:
            goals.append(self.run_goal(client, goal, map_in_world))
        if self.config.obstacle_goal:
            goals.append(self.run_obstacle(client, self.config.obstacle_goal, map_in_world))
        self.result["goals"] = goals


    def run_obstacle(self, client, goal: dict, map_in_world) -> dict:
        """Experiment 3: a person steps onto the plan ~1.2 m ahead of the moving robot (once it has
        driven ``~obstacle_after`` m towards the goal, at a point within ``~obstacle_bearing``
        degrees of its heading: in front of it, as the thesis's person did)."""
        cfg = self.config
        pub = rospy.Publisher("sim/obstacle", Marker, queue_size=1, latch=True)
        placed = {}

        with self.lock:
            start_index = len(self.truth)

        def place():
            plan = self.latest_plan
            if placed or plan is None or len(plan) < 2:
                return None
            if path_length(self.truth_since(start_index)[:, 1:]) < cfg.obstacle_after:
                return None               # the person steps in front of a robot under way
            spot = obstacle_spot(transform_points(plan, map_in_world), self.truth_now(),
                                 cfg.obstacle_ahead, math.radians(cfg.obstacle_bearing))
            if spot is None:
                return None
            self.publish_person(pub, *spot)
            placed.update(x=spot[0], y=spot[1], t=rospy.get_time())
            rospy.loginfo("experiment: a person steps onto the path at (%.2f, %.2f), %.1f m ahead of the robot",
                          spot[0], spot[1], cfg.obstacle_ahead)
            return {"obstacle": [spot[0], spot[1], cfg.obstacle_radius]}

        outcome = self.run_goal(client, goal, map_in_world, during=place)
        if placed:
            # from when the person stood there: earlier goals may have driven through that spot
            clearance = closest_approach(self.truth_since(0), placed["x"], placed["y"],
                                         cfg.obstacle_radius, placed["t"])
            outcome["note"] = f"obstacle placed; closest approach {clearance:.2f} m from its edge"
            outcome["obstacle_clearance"] = clearance
        else:
            outcome["note"] = "no plan seen: obstacle not placed"
        return outcome

    def publish_person(self, pub: rospy.Publisher, x: float, y: float) -> None:
        """The person, for the simulator: a 1.7 m cylinder at (x, y) in the map."""
        m = Marker()
        m.header.frame_id = "map"
        m.header.stamp = rospy.Time.now()
        m.ns, m.id, m.type, m.action = "person", 0, Marker.CYLINDER, Marker.ADD
        m.pose.position.x, m.pose.position.y = x, y
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = 2 * self.config.obstacle_radius
        m.scale.z = 1.7
        pub.publish(m)


class SoakStage(GoalStage):
    """Random goals in free space for ~duration [s] of simulated time (the soak benchmark)."""

    def run(self) -> None:
        from ..grid import distance_field
        from ..mapio import load_map
        cfg = self.config
        world = load_map(cfg.world_map)
        rng = np.random.default_rng(cfg.seed)
        clearance = distance_field(world.occupied | world.unknown, world.info.resolution)
        rows, cols = np.nonzero(clearance >= cfg.goal_clearance)
        client = self.move_base()
        if client is None:
            return
        if cfg.localize == "auto":     # global localisation first, as a user without a pose would
            self.localize()
            if self.result.get("convergence_time") is None:
                self.result["notes"].append("not localised: no goals sent")
                return
        rospy.sleep(5.0)
        self.result["stats_start"] = node_stats()
        t0 = rospy.get_time()
        goals = []
        samples = self.result["stats_samples"] = [(0.0, self.result["stats_start"])]
        while not rospy.is_shutdown() and rospy.get_time() - t0 < cfg.duration:
            i = rng.integers(len(rows))
            x, y = world.info.cell_to_world(cols[i], rows[i])
            goal = {"name": f"random {len(goals) + 1}", "x": float(x), "y": float(y),
                    "yaw": float(rng.uniform(-math.pi, math.pi))}
            goals.append(self.run_goal(client, goal, (0.0, 0.0, 0.0)))
            samples.append((rospy.get_time() - t0, node_stats()))   # memory over time
            rospy.loginfo("experiment: soak: %.0f of %.0f s, %d goals, %d reached, %d collisions",
                          rospy.get_time() - t0, cfg.duration, len(goals),
                          sum(g["status"] == "reached" for g in goals), self.collisions)
        self.result["goals"] = goals
        self.result["stats_end"] = node_stats()
        self.result["duration"] = rospy.get_time() - t0


STAGE_CLASSES: Dict[str, Type[Stage]] = {"mapping": MappingStage, "navigation": NavigationStage,
                                         "soak": SoakStage}


def make_stage(config: Optional[StageConfig] = None) -> Stage:
    """The stage ``~stage`` names, with the private parameters (loaded here when not given)."""
    if config is None:
        config = load_config(StageConfig, "experiment_stage")
    return STAGE_CLASSES[config.stage](config)


def main() -> None:
    rospy.init_node("experiment_stage")
    stage = make_stage()
    try:
        stage.run()
    except rospy.ROSInterruptException:
        pass
    finally:
        stage.finish()

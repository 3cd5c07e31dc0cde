"""What one experiment stage is told (:class:`StageConfig`, ``experiment_stage``'s private
parameters) and the geometry its unknown-obstacle experiment decides by. No rospy: the ROS side is
:mod:`diffbot_nav_py.ros.experiment_stage_node`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from diffbot_base.geometry import wrap_angle
from diffbot_base.params import check_ranges, param_error, ranged

STAGES = ("mapping", "navigation", "soak")
LOCALIZE_MODES = ("auto", "initial_pose")
GOAL_KEYS = ("name", "x", "y", "yaw")
# the person only steps in while at least this much plan [m] is left beyond the spot
OBSTACLE_PLAN_MARGIN = 0.8


@dataclass(frozen=True)
class StageConfig:
    """Private parameters of ``experiment_stage`` (times are ROS seconds)."""

    stage: str = ranged("", choices=STAGES)   # required: mapping, navigation or soak
    output: str = ""                    # JSON file the recording is written to
    plan_topic: str = "move_base/NavfnROS/plan"
    # mapping
    map_name: str = ""                  # map_saver -f
    tour_timeout: float = ranged(900.0, gt=0)   # the scripted operator's tour must end within this [s]
    # navigation
    map_in_world: Tuple[float, float, float] = (0.0, 0.0, 0.0)   # the saved map's frame [m, rad]
    goals: List[Dict[str, Any]] = field(default_factory=list)     # [{name, x, y, yaw}] in the world
    obstacle_goal: Dict[str, Any] = field(default_factory=dict)   # {name, x, y, yaw} or empty
    obstacle_ahead: float = ranged(1.2, ge=0)     # the person steps onto the plan this far ahead [m]
    obstacle_radius: float = ranged(0.2, ge=0)    # [m]
    obstacle_after: float = ranged(0.3, ge=0)     # once the robot drove this far towards the goal [m]
    obstacle_bearing: float = ranged(20.0, ge=0)  # within this of the robot's heading [deg]
    goal_timeout: float = ranged(400.0, gt=0)     # [s]
    localize: str = ranged("auto", choices=LOCALIZE_MODES)  # auto (the auto_localizer's service) or initial_pose
    localize_attempts: int = ranged(2, gt=0)      # calls of ``localize`` at most
    # soak
    world_map: str = ""                 # map yaml the random goals are drawn on
    duration: float = ranged(1800.0, gt=0)        # [s]
    seed: int = 1
    goal_clearance: float = ranged(0.45, ge=0)    # random goals this far from obstacles and unknown [m]

    def __post_init__(self) -> None:
        check_ranges(self)
        needed = {"output": True, "map_name": self.stage == "mapping",
                  "world_map": self.stage == "soak"}
        for name, required in needed.items():
            if required and not getattr(self, name):
                raise param_error(name, f"set for the {self.stage} stage", getattr(self, name))
        try:
            pose = tuple(float(v) for v in self.map_in_world)
        except (TypeError, ValueError):
            pose = ()
        if len(pose) != 3:
            raise param_error("map_in_world", "[x, y, yaw]", self.map_in_world)
        object.__setattr__(self, "map_in_world", pose)

        def is_goal(goal: Any) -> bool:
            return isinstance(goal, dict) and all(k in goal for k in GOAL_KEYS)
        if not all(is_goal(goal) for goal in self.goals):
            raise param_error("goals", "a list of {name, x, y, yaw}", self.goals)
        if self.obstacle_goal and not is_goal(self.obstacle_goal):
            raise param_error("obstacle_goal", "{name, x, y, yaw} or empty", self.obstacle_goal)


def obstacle_spot(plan: np.ndarray, robot, ahead: float,
                  max_bearing: float) -> Optional[Tuple[float, float]]:
    """Where the person steps onto the path: the point ``ahead`` [m] along the plan ((N, 2) in
    the world) from its point nearest the robot at ``robot`` (x, y, yaw), if the plan goes on at
    least ``OBSTACLE_PLAN_MARGIN`` beyond it and it is within ``max_bearing`` [rad] of the robot's
    heading (in front of it, where its Kinect looks); None while not."""
    plan = np.asarray(plan, float).reshape(-1, 2)
    start = int(np.argmin(np.hypot(plan[:, 0] - robot[0], plan[:, 1] - robot[1])))
    seg = np.hypot(np.diff(plan[start:, 0]), np.diff(plan[start:, 1]))
    along = np.concatenate([[0.0], np.cumsum(seg)])
    if along[-1] < ahead + OBSTACLE_PLAN_MARGIN:
        return None               # too close to the goal for the experiment: wait for more plan
    i = start + int(np.searchsorted(along, ahead))
    x, y = float(plan[i, 0]), float(plan[i, 1])
    if abs(wrap_angle(math.atan2(y - robot[1], x - robot[0]) - robot[2])) > max_bearing:
        return None
    return x, y


def closest_approach(truth: np.ndarray, x: float, y: float, radius: float, since: float) -> float:
    """The robot's closest approach [m] to the edge of a round obstacle at (x, y), from the
    ground-truth rows (t, x, y, yaw) since ``since`` (all rows if there are none: earlier goals
    may have driven through that spot)."""
    rows = np.asarray(truth, float).reshape(-1, 4)
    after = rows[rows[:, 0] >= since]
    rows = after if len(after) else rows
    return float(np.hypot(rows[:, 1] - x, rows[:, 2] - y).min()) - radius

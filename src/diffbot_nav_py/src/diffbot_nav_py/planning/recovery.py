"""move_base's recovery behaviours, as step-wise objects so that a cancel can stop them (no ROS).

Upstream's runBehavior() blocks until done (navigation#34: a cancel waits for the whole
recovery); here move_base calls :meth:`step` once per control cycle and may stop between steps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Tuple

import numpy as np

from diffbot_base.geometry import wrap_angle
from diffbot_base.params import check_ranges, ranged

CLEAR_TYPE = "clear_costmap_recovery/ClearCostmapRecovery"
ROTATE_TYPE = "rotate_recovery/RotateRecovery"


@dataclass(frozen=True)
class ClearCostmapConfig:
    reset_distance: float = 3.0            # m, side of the square kept around the robot
    invert_area_to_clear: bool = False     # clear inside the square instead
    force_updating: bool = False           # update the costmaps right after clearing
    affected_maps: str = ranged("both", choices=("local", "global", "both"))
    layer_names: Tuple[str, ...] = ("obstacles",)

    def __post_init__(self) -> None:
        check_ranges(self)
        if isinstance(self.layer_names, str):
            object.__setattr__(self, "layer_names", (self.layer_names,))
        else:
            object.__setattr__(self, "layer_names", tuple(str(n) for n in self.layer_names))


@dataclass(frozen=True)
class RotateConfig:
    sim_granularity: float = 0.017         # rad between collision checks
    frequency: float = 20.0                # Hz (move_base steps it at controller_frequency)
    # read from ~TrajectoryPlannerROS/ as upstream does
    acc_lim_theta: float = 3.2
    max_vel_theta: float = 1.0
    min_in_place_vel_theta: float = 0.4
    yaw_goal_tolerance: float = 0.10


@dataclass
class RecoveryContext:
    """What a recovery step sees. Poses are (x, y, yaw) in each costmap's frame."""

    global_costmap: object = None
    local_costmap: object = None
    global_pose: Optional[Tuple[float, float, float]] = None
    local_pose: Optional[Tuple[float, float, float]] = None
    collides: Optional[Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]] = None  # local frame


@dataclass
class RecoveryStep:
    done: bool
    vtheta: float = 0.0
    message: str = ""


class ClearCostmapRecovery:
    """Resets the named layers outside a square of side reset_distance around the robot."""

    def __init__(self, name: str, config: ClearCostmapConfig = ClearCostmapConfig()) -> None:
        self.name = name
        self.type = CLEAR_TYPE
        self.config = config

    def start(self, ctx: RecoveryContext) -> None:
        pass

    def step(self, ctx: RecoveryContext) -> RecoveryStep:
        c = self.config
        cleared = []
        for which, costmap, pose in (("global", ctx.global_costmap, ctx.global_pose),
                                     ("local", ctx.local_costmap, ctx.local_pose)):
            if c.affected_maps not in (which, "both") or costmap is None or pose is None:
                continue
            n = costmap.clear_around(pose[0], pose[1], c.reset_distance, list(c.layer_names),
                                     c.invert_area_to_clear)
            cleared.append(f"{which}: {n} layer(s)")
        return RecoveryStep(True, 0.0, f"{self.name}: cleared beyond {c.reset_distance:.2f} m "
                            f"({', '.join(cleared) or 'nothing'})")


class RotateRecovery:
    """Rotates one full turn in place, stopping if the footprint would hit something."""

    def __init__(self, name: str, config: RotateConfig = RotateConfig()) -> None:
        self.name = name
        self.type = ROTATE_TYPE
        self.config = config
        self.start_yaw = 0.0
        self.got_180 = False

    def start(self, ctx: RecoveryContext) -> None:
        self.start_yaw = ctx.local_pose[2] if ctx.local_pose is not None else 0.0
        self.got_180 = False

    def step(self, ctx: RecoveryContext) -> RecoveryStep:
        c = self.config
        if ctx.local_pose is None:
            return RecoveryStep(True, 0.0, f"{self.name}: no robot pose; rotation skipped")
        x, y, yaw = ctx.local_pose
        if not self.got_180:
            to_180 = abs(wrap_angle(self.start_yaw + math.pi - yaw))
            dist_left = math.pi + to_180
            if to_180 < c.yaw_goal_tolerance:
                self.got_180 = True
        if self.got_180:
            dist_left = abs(wrap_angle(self.start_yaw - yaw))
            if dist_left <= c.yaw_goal_tolerance:
                return RecoveryStep(True, 0.0, f"{self.name}: full turn done")
        if ctx.collides is not None:
            thetas = yaw + np.arange(0.0, dist_left, c.sim_granularity)
            hit = ctx.collides(np.full(thetas.shape, x), np.full(thetas.shape, y), thetas)
            if np.any(hit):
                return RecoveryStep(True, 0.0, f"{self.name}: can't rotate in place because there "
                                    "is a potential collision")
        vel = math.sqrt(2 * c.acc_lim_theta * dist_left)
        vel = min(max(vel, c.min_in_place_vel_theta), c.max_vel_theta)
        return RecoveryStep(False, vel)

"""move_base's executive: the PLANNING / CONTROLLING / CLEARING state machine (no ROS).

The node feeds :meth:`MoveBase.cycle` once per control period with the robot's poses, the
costmaps and the time; the cycle plans (on a new goal, at planner_frequency, after a controller
failure), controls, or steps a recovery, and says what to publish and whether the goal ended.
Upstream's rules (navstack.md §9) are kept; the differences are listed in docs/move_base.md:
recoveries are stepped (a cancel stops them), a goal inside an obstacle or off the map is
aborted at once, and the robot is stopped (zero command) whenever a cycle cannot vouch for it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import List, Optional, Tuple

import numpy as np

from diffbot_base.geometry import quaternion_is_valid, quaternion_to_matrix
from diffbot_base.params import check_ranges, ranged

from ..costmap.collision import footprint_cost
from ..costmap.costmap2d import FREE_SPACE
from .local_planner import LocalPlanner
from .navfn import NavfnPlanner, PlanResult
from .recovery import RecoveryContext

PLANNING, CONTROLLING, CLEARING = "PLANNING", "CONTROLLING", "CLEARING"
PLANNING_R, CONTROLLING_R, OSCILLATION_R = "PLANNING_R", "CONTROLLING_R", "OSCILLATION_R"

ABORT_TEXT = {
    PLANNING_R: "Failed to find a valid plan. Even after executing recovery behaviors.",
    CONTROLLING_R: "Failed to find a valid control. Even after executing recovery behaviors.",
    OSCILLATION_R: "Robot is oscillating. Even after executing recovery behaviors.",
}

CIRCUMSCRIBED_RADIUS = 0.46    # m, upstream's default of ~local_costmap/circumscribed_radius
GLOBAL_PLANNERS = ("navfn/NavfnROS", "global_planner/GlobalPlanner")
LOCAL_PLANNERS = ("base_local_planner/TrajectoryPlannerROS", "dwa_local_planner/DWAPlannerROS")


def goal_quaternion_valid(x: float, y: float, z: float, w: float) -> bool:
    """move_base's isQuaternionValid: a rotation (finite, not zero) purely about z (the rotated
    z axis within 1e-3 of z)."""
    if not quaternion_is_valid(x, y, z, w):
        return False
    return abs(quaternion_to_matrix(x, y, z, w)[2, 2] - 1.0) <= 1e-3


@dataclass(frozen=True)
class MoveBaseConfig:
    """move_base's private parameters (runtime = C++ defaults)."""

    base_global_planner: str = ranged("navfn/NavfnROS", choices=GLOBAL_PLANNERS)
    base_local_planner: str = ranged("base_local_planner/TrajectoryPlannerROS", choices=LOCAL_PLANNERS)
    planner_frequency: float = ranged(0.0, ge=0)   # Hz; 0: plan on a new goal or when control fails
    controller_frequency: float = ranged(20.0, gt=0)   # Hz
    planner_patience: float = 5.0          # s of failed planning before recoveries
    controller_patience: float = 15.0      # s of failed control before recoveries
    max_planning_retries: int = -1         # -1: unlimited (patience decides)
    oscillation_timeout: float = 0.0       # s; 0: off
    oscillation_distance: float = 0.5      # m
    recovery_behavior_enabled: bool = True
    clearing_rotation_allowed: bool = True
    conservative_reset_dist: float = 3.0   # m
    shutdown_costmaps: bool = False
    make_plan_clear_costmap: bool = True
    make_plan_add_unreachable_goal: bool = True
    clearing_radius: float = -1.0          # m; < 0: local_costmap/circumscribed_radius
    restore_defaults: bool = False         # accepted (dynamic_reconfigure only)
    odom_timeout: float = 1.0              # s; extra: older odom stops the robot (0: off)

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass
class CycleInput:
    now: float
    global_pose: Optional[Tuple[float, float, float]]     # robot in the global costmap frame
    local_pose: Optional[Tuple[float, float, float]]      # robot in the local costmap frame
    velocity: Optional[Tuple[float, float, float]]        # from odom (None: stale / missing)
    global_to_local: Optional[Tuple[float, float, float]]  # (tx, ty, yaw): global -> local frame
    global_costmap: object = None                         # LayeredCostmap
    local_costmap: object = None                          # LayeredCostmap
    local_current: bool = True


@dataclass
class CycleOutput:
    cmd: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    publish_cmd: bool = True
    outcome: Optional[str] = None          # None (still active), "succeeded", "aborted"
    text: str = ""
    new_plan: Optional[np.ndarray] = None  # (N, 3) global plan to publish
    local_plan: Optional[np.ndarray] = None
    recovery: Optional[Tuple[int, int, str]] = None  # (index, total, name) when one starts
    warnings: List[str] = field(default_factory=list)
    errors: List[str] = field(default_factory=list)


class MoveBase:
    def __init__(self, config: MoveBaseConfig, global_planner: NavfnPlanner, local_planner: LocalPlanner,
                 recoveries: list, clearing_radius: float = CIRCUMSCRIBED_RADIUS) -> None:
        self.config = config
        self.global_planner = global_planner
        self.local_planner = local_planner
        self.recoveries = recoveries
        self.clearing_radius = clearing_radius
        self.goal: Optional[Tuple[float, float, float]] = None
        self.reset_state()

    # goal handling ------------------------------------------------------------------------------
    def reset_state(self) -> None:
        self.state = PLANNING
        self.recovery_index = 0
        self.recovery_trigger = PLANNING_R
        self.active_recovery = None
        self.plan: Optional[np.ndarray] = None
        self.last_plan_time = -math.inf

    @property
    def active(self) -> bool:
        return self.goal is not None

    def set_goal(self, goal: Tuple[float, float, float], now: float) -> None:
        """A new goal (x, y, yaw) in the global frame; pre-empts the current one."""
        self.reset_state()
        self.goal = tuple(float(v) for v in goal)
        self.last_valid_control = now
        self.last_valid_plan = now
        self.last_oscillation_reset = now
        self.oscillation_pose: Optional[Tuple[float, float]] = None
        self.planning_retries = 0
        self.checked_goal = False

    def cancel(self) -> None:
        self.goal = None
        self.reset_state()

    def _finish(self, outcome: str, text: str, out: CycleOutput) -> CycleOutput:
        self.goal = None
        self.reset_state()
        out.outcome, out.text = outcome, text
        out.cmd, out.publish_cmd = (0.0, 0.0, 0.0), True
        return out

    # planning -----------------------------------------------------------------------------------
    def make_plan(self, costmap, start_xy, goal, tolerance=None) -> PlanResult:
        return self.global_planner.make_plan(costmap.master, start_xy, goal, tolerance,
                                             clear_radius=getattr(costmap, "inscribed_radius", 0.0))

    def external_plan(self, costmap, start, goal, tolerance: float) -> PlanResult:
        """A plan for the ``~make_plan`` service (from ``start`` (x, y, ...) to ``goal`` (x, y, yaw)).

        With make_plan_clear_costmap the clearing_radius square around the start is planned as
        free (the costmap is restored after); with make_plan_add_unreachable_goal the path ends
        at the goal even when the plan stops short of it (within the tolerance)."""
        c = self.config
        master = costmap.master
        saved = None
        if c.make_plan_clear_costmap:
            saved = master.data.copy()
            side = 2 * self.clearing_radius
            master.data[master.window_mask(start[0], start[1], side, side)] = FREE_SPACE
        try:
            result = self.make_plan(costmap, start[:2], goal, max(tolerance, 0.0))
        finally:
            if saved is not None:
                master.data[...] = saved
        path = result.path
        if (result.ok and c.make_plan_add_unreachable_goal
                and math.hypot(path[-1, 0] - goal[0], path[-1, 1] - goal[1]) > 1e-9):
            result = replace(result, path=np.vstack([path, goal]))
        return result

    def _plan(self, inp: CycleInput, out: CycleOutput) -> bool:
        gcm = inp.global_costmap
        result = self.make_plan(gcm, inp.global_pose[:2], self.goal)
        self.last_plan_time = inp.now
        if result.ok:
            self.plan = result.path
            self.last_valid_plan = inp.now
            self.planning_retries = 0
            self.local_planner.set_plan(result.path)
            out.new_plan = result.path
            if self.recovery_trigger == PLANNING_R:
                self.recovery_index = 0
            if self.state == PLANNING:
                self.state = CONTROLLING
            return True
        self.planning_retries += 1
        out.warnings.append(result.message)
        c = self.config
        if (inp.now > self.last_valid_plan + c.planner_patience
                or (c.max_planning_retries >= 0 and self.planning_retries > c.max_planning_retries)):
            self.state = CLEARING
            self.recovery_trigger = PLANNING_R
        return False

    def goal_rejection(self, inp: CycleInput) -> Optional[str]:
        """Why the goal can never be reached on the global costmap (None when it may be)."""
        gcm = inp.global_costmap
        gx, gy, _ = self.goal
        tol = self.global_planner.config.default_tolerance
        col, row, inside = gcm.master.world_to_map(gx, gy)
        if tol <= 0 and not bool(inside):
            return (f"The goal ({gx:.2f}, {gy:.2f}) is off the global costmap; "
                    "Planning will always fail to this goal.")
        if self.global_planner.goal_blocked(gcm.master, gx, gy, tol):
            return (f"The goal ({gx:.2f}, {gy:.2f}) lies in an obstacle (or its inscribed inflation) "
                    f"of the global costmap and no free cell is within default_tolerance {tol:.2f} m; "
                    "not moving.")
        return None

    # the cycle ----------------------------------------------------------------------------------
    def cycle(self, inp: CycleInput) -> CycleOutput:
        out = CycleOutput()
        c = self.config
        if self.goal is None:
            out.publish_cmd = False
            return out
        if inp.global_pose is None or inp.local_pose is None:
            out.warnings.append("no robot pose (tf lost or too old): stopping")
            return out
        if inp.velocity is None and inp.now >= 0:
            out.warnings.append("no recent odometry: stopping")
            return out
        if not getattr(inp.global_costmap, "initialized", True):
            # upstream's costmap blocks until the static map arrives; here the goal waits for it
            out.warnings.append("waiting for the map of the global costmap's static layer")
            self.last_valid_plan = self.last_valid_control = inp.now
            return out
        if not self.checked_goal:
            self.checked_goal = True
            why = self.goal_rejection(inp)
            if why is not None:
                out.errors.append(why)
                return self._finish("aborted", why, out)
        # oscillation bookkeeping
        x, y = inp.global_pose[0], inp.global_pose[1]
        if self.oscillation_pose is None or math.hypot(x - self.oscillation_pose[0], y - self.oscillation_pose[1]) >= c.oscillation_distance:
            self.last_oscillation_reset = inp.now
            self.oscillation_pose = (x, y)
            if self.recovery_trigger == OSCILLATION_R:
                self.recovery_index = 0
        if not inp.local_current:
            out.warnings.append("Sensor data is out of date, we're not going to allow commanding of "
                                "the base for safety")
            return out
        if self.state == PLANNING:
            if self._plan(inp, out):
                pass
            else:
                return out
        elif (self.state == CONTROLLING and c.planner_frequency > 0
              and inp.now - self.last_plan_time >= 1.0 / c.planner_frequency):
            self._plan(inp, out)
            if self.state == CLEARING:
                return out
        if self.state == CONTROLLING:
            return self._control(inp, out)
        if self.state == CLEARING:
            return self._clear(inp, out)
        return out

    def _control(self, inp: CycleInput, out: CycleOutput) -> CycleOutput:
        c = self.config
        if self.local_planner.is_goal_reached():
            return self._finish("succeeded", "Goal reached.", out)
        if c.oscillation_timeout > 0 and self.last_oscillation_reset + c.oscillation_timeout < inp.now:
            self.state = CLEARING
            self.recovery_trigger = OSCILLATION_R
            return out
        cmd = self.local_planner.compute_velocity_commands(
            inp.local_costmap.master, inp.local_pose, inp.velocity, inp.global_to_local,
            inp.global_costmap.master if inp.global_costmap is not None else None,
            inp.local_costmap.seen())
        if cmd.ok:
            self.last_valid_control = inp.now
            out.cmd = (cmd.vx, cmd.vy, cmd.vtheta)
            out.local_plan = cmd.local_plan
            if self.recovery_trigger == CONTROLLING_R:
                self.recovery_index = 0
            if self.local_planner.is_goal_reached():
                return self._finish("succeeded", "Goal reached.", out)
            return out
        out.warnings.append(f"local planner: {cmd.message}")
        if inp.now > self.last_valid_control + c.controller_patience:
            self.state = CLEARING
            self.recovery_trigger = CONTROLLING_R
        else:
            self.last_valid_plan = inp.now
            self.planning_retries = 0
            self.state = PLANNING
        return out

    def _clear(self, inp: CycleInput, out: CycleOutput) -> CycleOutput:
        c = self.config
        lcm = inp.local_costmap
        collides = None
        if lcm is not None:
            def collides(xs, ys, ths):
                return footprint_cost(lcm.master, lcm.footprint, xs, ys, ths)[1]
        ctx = RecoveryContext(inp.global_costmap, lcm, inp.global_pose, inp.local_pose, collides)
        if self.active_recovery is None:
            if not (c.recovery_behavior_enabled and self.recovery_index < len(self.recoveries)):
                text = ABORT_TEXT[self.recovery_trigger]
                out.errors.append(text)
                return self._finish("aborted", text, out)
            self.active_recovery = self.recoveries[self.recovery_index]
            self.active_recovery.start(ctx)
            out.recovery = (self.recovery_index, len(self.recoveries), self.active_recovery.name)
        step = self.active_recovery.step(ctx)
        if step.message:
            out.warnings.append(step.message)
        if not step.done:
            out.cmd = (0.0, 0.0, step.vtheta)
            return out
        self.active_recovery = None
        self.last_oscillation_reset = inp.now
        self.last_valid_plan = inp.now
        self.planning_retries = 0
        self.state = PLANNING
        self.recovery_index += 1
        return out

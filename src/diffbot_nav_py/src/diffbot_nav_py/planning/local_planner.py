"""base_local_planner's TrajectoryPlannerROS: the local planner move_base calls (no ROS).

Puts the global plan into the local costmap's frame, prunes and windows it, handles the goal
tolerances (stop, then rotate in place to the goal yaw) and otherwise asks
:class:`.trajectory.TrajectoryPlanner` for the best command; :func:`limit_acceleration` clamps
what the node publishes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np

from diffbot_base.geometry import wrap_angle

from ..costmap.costmap2d import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from ..costmap.footprint import pad_footprint, penetration, place, polygon_cells
from .trajectory import TrajectoryPlanner
from .trajectory_config import TrajectoryPlannerConfig


@dataclass
class Command:
    ok: bool
    vx: float = 0.0
    vy: float = 0.0
    vtheta: float = 0.0
    local_plan: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    message: str = ""


class LocalPlanner:
    """TrajectoryPlannerROS: plan handling, goal tolerances, stopping and rotating at the goal."""

    def __init__(self, config: TrajectoryPlannerConfig, footprint: np.ndarray,
                 inscribed_radius: float, circumscribed_radius: float) -> None:
        self.config = config
        self.planner = TrajectoryPlanner(config, footprint, inscribed_radius, circumscribed_radius)
        self.plan: np.ndarray = np.zeros((0, 3))
        self.xy_latch = False
        self.rotating_to_goal = False
        self.reached_goal = False
        self._blocked_cache = None       # (key, global costmap data, blocked): global_blocked's last

    def set_plan(self, plan: np.ndarray) -> None:
        """A new global plan (N, 3) in the global frame: resets the goal latch (as upstream).

        The oscillation flags stay (as upstream: only moving oscillation_reset_dist resets them).
        Resetting them here, with planner_frequency 1 Hz, let the robot turn left and right in
        turn for ever in front of a goal behind it."""
        self.plan = np.asarray(plan, dtype=float).reshape(-1, 3).copy()
        self.xy_latch = False
        self.rotating_to_goal = False
        self.reached_goal = False

    def is_goal_reached(self) -> bool:
        return self.reached_goal

    def local_window(self, plan_local: np.ndarray, pose, costmap: Costmap2D) -> Tuple[np.ndarray, int]:
        """(the part of the plan within the local window, index of its first point) as transformGlobalPlan."""
        info = costmap.info
        thr = max(info.size_x, info.size_y) / 2.0
        d = np.hypot(plan_local[:, 0] - pose[0], plan_local[:, 1] - pose[1])
        start = int(np.argmax(d < thr)) if (d < thr).any() else len(d)
        stop = start
        while stop < len(d) and d[stop] < thr:
            stop += 1
        # beyond upstream: also stop once the plan has run thr metres (arc length) past the point
        # nearest the robot, so that a plan that turns back inside the window (through a door, round
        # a wall the sensor has not seen) puts the local goal before the turn, not behind the wall
        seg = np.hypot(*np.diff(plan_local[start:stop, :2], axis=0).T) if stop - start > 1 else np.zeros(0)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        nearest = int(np.argmin(d[start:stop])) if stop > start else 0
        keep = int(np.searchsorted(arc, arc[nearest] + thr, side="right")) if stop > start else 0
        return plan_local[start:start + max(keep, 1)], start

    def prune(self, plan_local: np.ndarray, pose) -> int:
        """Index of the first plan point within 1 m of the robot (points before it are passed)."""
        d2 = (plan_local[:, 0] - pose[0]) ** 2 + (plan_local[:, 1] - pose[1]) ** 2
        near = np.flatnonzero(d2 < 1.0)
        return int(near[0]) if near.size else 0

    def global_blocked(self, costmap: Costmap2D, global_costmap: Optional[Costmap2D], global_to_local,
                       pose=None):
        """Bool grid (local geometry): cells that are inscribed/lethal in the global costmap,
        except under the robot's footprint (the robot is there: a global obstacle under it is a
        localisation error and must not make every rollout start in a blocked cell)."""
        if global_costmap is None or not self.config.wavefront_global_obstacles:
            return None
        info = costmap.info
        blocked = self._global_blocked_base(info, global_costmap, global_to_local).copy()
        if pose is not None and len(self.planner.footprint) >= 3:
            cols, rows = self.planner.footprint_cells(info, pose)
            blocked[rows, cols] = False
        return blocked

    def _global_blocked_base(self, info, global_costmap: Costmap2D, global_to_local) -> np.ndarray:
        """global_blocked before the footprint is opened (read-only). It depends only on the
        local grid's placement, the transform and the global costmap, which change more slowly
        than the control cycle (the robot crosses a local cell, amcl corrects, the global costmap
        updates at 2 Hz): the last result is kept while all three stay the same."""
        key = (info, tuple(float(v) for v in global_to_local), global_costmap.info)
        cached = self._blocked_cache
        if (cached is not None and cached[0] == key and cached[1].shape == global_costmap.data.shape
                and np.array_equal(cached[1], global_costmap.data)):
            return cached[2]
        cx, cy = info.cell_to_world(np.arange(info.width), np.arange(info.height))
        tx, ty, tyaw = global_to_local           # local = T(global)  ->  global = T^-1(local)
        c, s = math.cos(tyaw), math.sin(tyaw)
        # c·(x - tx) + s·(y - ty) over the grid of cell centres: the products depend on the column
        # or the row only, so they are formed once per column / row (the same floats as per cell)
        ax, ay = cx - tx, cy - ty
        gx = (c * ax)[None, :] + (s * ay)[:, None]
        gy = (-s * ax)[None, :] + (c * ay)[:, None]
        cost = global_costmap.cost_at(gx, gy, outside=0)
        blocked = (cost == LETHAL_OBSTACLE) | (cost == INSCRIBED_INFLATED_OBSTACLE)
        blocked.setflags(write=False)
        self._blocked_cache = (key, global_costmap.data.copy(), blocked)
        return blocked

    def compute_velocity_commands(self, costmap: Costmap2D, pose, vel, global_to_local,
                                  global_costmap: Optional[Costmap2D] = None,
                                  seen: Optional[np.ndarray] = None) -> Command:
        """One control step. ``pose`` (x, y, yaw) and ``vel`` (vx, vy, vθ; from odom) in the local
        costmap frame; ``global_to_local`` (tx, ty, yaw) maps plan coordinates into it; ``seen``
        the local costmap's seen floor (used with blind_reverse false)."""
        c = self.config
        self.planner.seen = seen
        if len(self.plan) == 0:
            return Command(False, message="no plan")
        raw = costmap                   # the wavefronts see lethal cells under the footprint as lethal
        gblocked = self.global_blocked(costmap, global_costmap, global_to_local, pose)
        costmap = self.clear_own_footprint(costmap, pose)
        tx, ty, tyaw = global_to_local
        cs, sn = math.cos(tyaw), math.sin(tyaw)
        px, py = self.plan[:, 0], self.plan[:, 1]
        local = np.column_stack([tx + cs * px - sn * py, ty + sn * px + cs * py,
                                 wrap_angle(self.plan[:, 2] + tyaw)])
        if c.prune_plan:
            first = self.prune(local, pose)
            if first > 0:
                self.plan = self.plan[first:]
                local = local[first:]
        window, _ = self.local_window(local, pose, costmap)
        if len(window) == 0:
            return Command(False, message="the global plan is not within the local costmap")
        goal = local[-1]
        goal_dist = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if self.xy_latch or goal_dist <= c.xy_goal_tolerance:
            if c.latch_xy_goal_tolerance:
                self.xy_latch = True
            angle = float(wrap_angle(goal[2] - pose[2]))
            if abs(angle) <= c.yaw_goal_tolerance:
                self.rotating_to_goal = False
                self.xy_latch = False
                self.reached_goal = True
                return Command(True, message="goal reached")
            self.planner.update_plan(raw, window, gblocked,
                                     pose)
            stopped = abs(vel[2]) <= c.rot_stopped_velocity and math.hypot(vel[0], vel[1]) <= c.trans_stopped_velocity
            if not self.rotating_to_goal and not stopped:
                return self.stop_with_acc_limits(costmap, pose, vel)
            self.rotating_to_goal = True
            return self.rotate_to_goal(costmap, pose, vel, goal[2])
        if not self.planner.update_plan(raw, window, gblocked,
                                        pose):
            return Command(False, message="None of the points of the global plan were in the local costmap")
        sample, cost, ro, k = self.planner.find_best(costmap, pose, vel)
        if cost < 0:
            n = len(ro.cost)
            return Command(False, message=f"no legal trajectory at ({pose[0]:.2f}, {pose[1]:.2f}): "
                           f"{int((ro.cost == -1).sum())} of {n} rollouts collide or leave the map, "
                           f"{int((ro.cost == -2).sum())} have no path to the local goal")
        traj = ro.poses[k, :ro.steps[k]]
        return Command(True, float(sample[0]), float(sample[1]), float(sample[2]), traj)

    def clear_own_footprint(self, costmap: Costmap2D, pose) -> Costmap2D:
        """A copy of the costmap where lethal and unknown cells under the robot's footprint
        *now* (and lethal cells its outline touches) count as inscribed: the obstacle layer
        clears the footprint at the pose of its last update, and a robot that moved since (or
        stands flush against an obstacle) must still be allowed to move away. Beyond upstream,
        those lethal cells become the planner's ``pressed`` cells: no rollout may bring one
        deeper into the footprint (so the robot backs off, and never pushes on or turns into
        what it stands against); moves into the obstacle also hit the lethal cells beyond."""
        self.planner.pressed = None
        fp = self.planner.footprint
        if len(fp) < 3:
            return costmap
        cols, rows = self.planner.footprint_cells(costmap.info, pose)
        under = costmap.data[rows, cols]
        hit = (under == LETHAL_OBSTACLE) | (under == NO_INFORMATION)
        # lethal cells just outside the footprint whose square the outline reaches into (their
        # centre within half a cell's diagonal): without them every rollout would start in collision
        res = costmap.info.resolution
        pcols, prows = polygon_cells(costmap.info, place(pad_footprint(fp, res), *pose))
        near = costmap.data[prows, pcols] == LETHAL_OBSTACLE
        pcols, prows = pcols[near], prows[near]
        centres = np.column_stack(costmap.info.cell_to_world(pcols, prows)).reshape(-1, 2)
        touch = penetration(centres, fp, *pose) >= -0.5 * math.sqrt(2.0) * res - 1e-9
        pcols, prows, centres = pcols[touch], prows[touch], centres[touch]
        if not hit.any() and not len(centres):
            return costmap
        out = Costmap2D(costmap.info, costmap.default_value)
        out.data = costmap.data.copy()
        out.data[rows[hit], cols[hit]] = INSCRIBED_INFLATED_OBSTACLE
        out.data[prows, pcols] = INSCRIBED_INFLATED_OBSTACLE
        if len(centres):
            self.planner.pressed = centres
            self.planner.pressed_pose = tuple(float(v) for v in pose)
        return out

    def stop_with_acc_limits(self, costmap, pose, vel) -> Command:
        c = self.config
        period = 1.0 / c.controller_frequency
        vx = math.copysign(max(0.0, abs(vel[0]) - c.acc_lim_x * period), vel[0])
        vy = math.copysign(max(0.0, abs(vel[1]) - c.acc_lim_y * period), vel[1])
        vth = math.copysign(max(0.0, abs(vel[2]) - c.acc_lim_theta * period), vel[2])
        if self.planner.check_trajectory(costmap, pose, vel, (vx, vy, vth)):
            return Command(True, vx, vy, vth, message="stopping at the goal")
        return Command(False, message="cannot stop without collision")

    def rotate_to_goal(self, costmap, pose, vel, goal_yaw) -> Command:
        c = self.config
        period = 1.0 / c.controller_frequency
        diff = float(wrap_angle(goal_yaw - pose[2]))
        if diff > 0:
            v = min(c.max_vel_theta, max(c.min_in_place_vel_theta, diff))
        else:
            v = max(c.min_vel_theta, min(-c.min_in_place_vel_theta, diff))
        max_acc = abs(vel[2]) + c.acc_lim_theta * period
        min_acc = abs(vel[2]) - c.acc_lim_theta * period
        v = math.copysign(min(max(abs(v), min_acc), max_acc), v)
        v = math.copysign(min(math.sqrt(2 * c.acc_lim_theta * abs(diff)), abs(v)), v)
        v = min(c.max_vel_theta, max(c.min_in_place_vel_theta, v)) if v > 0 else \
            max(c.min_vel_theta, min(-c.min_in_place_vel_theta, v))
        if self.planner.check_trajectory(costmap, pose, vel, (0.0, 0.0, v)):
            return Command(True, 0.0, 0.0, v, message="rotating to the goal")
        return Command(False, message="cannot rotate in place to the goal orientation (collision)")


def limit_acceleration(previous: Tuple[float, float, float], command: Tuple[float, float, float],
                       config: TrajectoryPlannerConfig, dt: float) -> Tuple[float, float, float]:
    """Clamp a command to the velocity limits and to acc_lim_* · dt from the previous command."""
    c = config
    vx = min(max(command[0], min(c.min_vel_x, c.escape_vel)), c.max_vel_x)
    vy = command[1] if c.holonomic_robot else 0.0
    vth = min(max(command[2], c.min_vel_theta), c.max_vel_theta)
    out = []
    for v, p, a in ((vx, previous[0], c.acc_lim_x), (vy, previous[1], c.acc_lim_y),
                    (vth, previous[2], c.acc_lim_theta)):
        out.append(min(max(v, p - a * dt), p + a * dt))
    return out[0], out[1], out[2]

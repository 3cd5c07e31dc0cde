"""base_local_planner's TrajectoryPlanner (rollout and DWA), vectorised: sample, simulate, score, choose.

No ROS. Every (vx, vy, vθ) sample is forward-simulated at once as one numpy array of shape
(samples, steps), footprint outlines are looked up in the local costmap for all poses together,
and the scores follow upstream: pdist·(path distance at the end point) + gdist·(goal distance at
the end point) + occdist·(max footprint/cell cost along the way), path and goal distances coming
from 4-connected wavefronts on the local grid (:mod:`.map_grid`).
Selection reproduces upstream's order and tie-breaking (forward samples, then in-place rotations
chosen by the goal distance heading_lookahead ahead, then escape backwards), including the
oscillation flags (stuck_left/right, oscillation_reset_dist) and escape mode.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from diffbot_base.geometry import wrap_angle

from ..costmap.costmap2d import LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from ..costmap.collision import footprint_cost
from ..costmap.footprint import penetration, place, polygon_cells
from .map_grid import MapGrid, densify
from .simulation import simulate
from .trajectory_config import TrajectoryPlannerConfig


@dataclass
class Rollouts:
    """All simulated trajectories of one cycle."""

    samples: np.ndarray      # (K, 3) sampled vx, vy, vθ
    poses: np.ndarray        # (K, S, 3) x, y, yaw; steps beyond a sample's own count repeat its last
    steps: np.ndarray        # (K,) simulated steps per sample
    cost: np.ndarray         # (K,) >= 0 legal; -1 footprint hit / off map; -2 no path from there


@dataclass
class Samples:
    """One cycle's samples (K, 3) in upstream's order: [0, n_fwd) forward, [n_fwd, n_str) strafing,
    [n_str, K - 1) in-place rotations (raw_th: their vθ before min_in_place_vel_theta), K - 1 escape."""

    samples: np.ndarray
    n_fwd: int
    n_str: int
    raw_th: np.ndarray
    dvth: float              # vθ step between the samples


class TrajectoryPlanner:
    """base_local_planner::TrajectoryPlanner: sample, simulate, score, choose."""

    def __init__(self, config: TrajectoryPlannerConfig, footprint: np.ndarray,
                 inscribed_radius: float, circumscribed_radius: float) -> None:
        self.config = config
        self.footprint = np.asarray(footprint, dtype=float)
        self.inscribed_radius = inscribed_radius
        self.circumscribed_radius = circumscribed_radius
        self.map_grid = MapGrid(config.goal_distance_metric)
        self.path_dist: Optional[np.ndarray] = None
        self.goal_dist: Optional[np.ndarray] = None
        self.final_goal: Optional[Tuple[float, float]] = None
        self.reset_oscillation()
        self.escaping = False
        self.escape_pose = (0.0, 0.0, 0.0)
        self.prev_xy = (0.0, 0.0)
        self._cells_key = None
        self._cells = (np.zeros(0, dtype=int), np.zeros(0, dtype=int))
        # the seen floor (bool grid in the local costmap's geometry; None: nothing seen yet), used
        # by find_best when blind_reverse is false
        self.seen: Optional[np.ndarray] = None
        # beyond upstream: centres (N, 2) of the lethal cells the robot is pressed against now
        # (under or touching its footprint; the local planner sets them each cycle). A rollout
        # that brings any of them deeper into (or nearer to) the footprint collides.
        self.pressed: Optional[np.ndarray] = None
        self.pressed_pose = (0.0, 0.0, 0.0)

    def reset_oscillation(self) -> None:
        self.stuck_left = self.stuck_right = False
        self.rotating_left = self.rotating_right = False
        self.strafe_left = self.strafe_right = False
        self.stuck_left_strafe = self.stuck_right_strafe = False

    def footprint_cells(self, info, pose) -> Tuple[np.ndarray, np.ndarray]:
        """(cols, rows) of the cells under the footprint at ``pose`` (read-only; the last result is
        kept: one control cycle asks for the same pose several times)."""
        key = (info, float(pose[0]), float(pose[1]), float(pose[2]), self.footprint.tobytes())
        if self._cells_key != key:
            cols, rows = polygon_cells(info, place(self.footprint, *key[1:4]))
            cols.setflags(write=False)
            rows.setflags(write=False)
            self._cells_key, self._cells = key, (cols, rows)
        return self._cells

    # map grids --------------------------------------------------------------------------------
    def update_plan(self, costmap: Costmap2D, plan_xy: np.ndarray,
                    extra_blocked: Optional[np.ndarray] = None, pose=None) -> bool:
        """Set the (local-frame) plan; compute the path/goal wavefronts. False if no plan cell is in the map."""
        self.final_goal = (float(plan_xy[-1, 0]), float(plan_xy[-1, 1])) if len(plan_xy) else None
        dense = densify(np.asarray(plan_xy, dtype=float)[:, :2], costmap.resolution)
        col, row, inside = costmap.world_to_map(dense[:, 0], dense[:, 1])
        known = inside & (costmap.data[row, col] != NO_INFORMATION)
        if not known.any():
            self.path_dist = self.goal_dist = None
            return False
        first = int(np.argmax(known))
        stop = np.flatnonzero(~known[first:])
        last = first + (int(stop[0]) if stop.size else len(known) - first)
        cells = np.column_stack([row[first:last], col[first:last]])
        pts = dense[first:last]
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]) / costmap.resolution
        unblock = None
        if pose is not None and len(self.footprint) >= 3:
            cols_fp, rows_fp = self.footprint_cells(costmap.info, pose)
            # inscribed (and globally blocked) cells under the robot open; lethal ones stay shut, or
            # the wavefront would leak through an obstacle the footprint overlaps
            keep = costmap.data[rows_fp, cols_fp] != LETHAL_OBSTACLE
            unblock = (rows_fp[keep], cols_fp[keep])
        self.path_dist, self.goal_dist = self.map_grid.compute(costmap, cells, extra_blocked, arc, unblock)
        return True

    # simulation -------------------------------------------------------------------------------
    def score(self, costmap: Costmap2D, poses: np.ndarray, steps: np.ndarray, dt: np.ndarray,
              reverse=None) -> np.ndarray:
        """Upstream's trajectory cost for each rollout (-1 collision / off map, -2 no path).

        ``reverse`` (mask (K,), costmap): the footprints of those rollouts are looked up in that
        costmap instead (blind_reverse false: the seen-floor costmap)."""
        c = self.config
        K, S, _ = poses.shape
        valid_step = np.arange(S)[None, :] < steps[:, None]
        x, y, th = poses[..., 0], poses[..., 1], poses[..., 2]
        info = costmap.info
        h, w = info.height, info.width
        flat_data = costmap.data.ravel()
        inv = 1.0 / info.resolution
        gx = (x - info.origin_x) * inv
        gy = (y - info.origin_y) * inv
        ci = np.floor(gx).astype(np.int64)
        ri = np.floor(gy).astype(np.int64)
        inside = (ci >= 0) & (ci < w) & (ri >= 0) & (ri < h)
        col = np.minimum(np.maximum(ci, 0), w - 1)      # = np.clip, without its overhead
        row = np.minimum(np.maximum(ri, 0), h - 1)
        cell = row * w + col
        centre = flat_data.take(cell).astype(float)
        # only the steps each rollout really simulates (rollouts have different step counts)
        fcost = np.zeros((K, S))
        hit = np.zeros((K, S), dtype=bool)
        groups = [(valid_step, costmap)]
        if reverse is not None and reverse[0].any():
            groups = [(valid_step & ~reverse[0][:, None], costmap), (valid_step & reverse[0][:, None], reverse[1])]
        for use, grid in groups:
            fcost[use], hit[use] = footprint_cost(grid, self.footprint, x[use], y[use], th[use])
        if self.pressed is not None and len(self.pressed) and len(self.footprint) >= 3:
            # pressed against an obstacle: its cells under the footprint count as passable (the
            # local planner's copy), so no step may bring one deeper in than it is now
            use = valid_step & ~hit
            start = penetration(self.pressed, self.footprint, *self.pressed_pose)
            depth = penetration(self.pressed, self.footprint, x[use], y[use], th[use])
            hit[use] |= (depth > start[None, :] + 1e-6).any(axis=1)
        bad = (~inside | hit) & valid_step
        occ = np.where(valid_step, np.maximum(fcost, centre), 0.0).max(1)
        n_cells = costmap.data.size
        impossible = float(n_cells)
        if self.path_dist is None:
            return np.full(K, -2.0)
        if self.path_dist.shape == (h, w):
            pd, gd = self.path_dist.ravel().take(cell), self.goal_dist.ravel().take(cell)
        else:
            pd, gd = self.path_dist[row, col], self.goal_dist[row, col]
        last = steps - 1
        k = np.arange(K)
        if c.simple_attractor and self.final_goal is not None:
            gx, gy = self.final_goal
            goal_d = (x[k, last] - gx) ** 2 + (y[k, last] - gy) ** 2
            path_d = np.zeros(K)
            no_path = np.zeros(K, dtype=bool)
            heading = np.zeros(K)
        else:
            if c.heading_scoring:
                t = np.arange(S)[None, :] * dt[:, None]
                use = (t >= c.heading_scoring_timestep) & (t < c.heading_scoring_timestep + dt[:, None]) & valid_step
                pick = np.where(use.any(1), np.argmax(use, 1), -1)
                has = pick >= 0
                pick = np.where(has, pick, 0)
                path_d = np.where(has, pd[k, pick], 0.0)
                goal_d = np.where(has, gd[k, pick], 0.0)
                heading = np.where(has, self._heading_diff(costmap, x[k, pick], y[k, pick], th[k, pick]), 0.0)
                checked = use
            else:
                path_d, goal_d = pd[k, last], gd[k, last]
                heading = np.zeros(K)
                checked = valid_step
            no_path = (((pd >= impossible) | (gd >= impossible)) & checked).any(1)
        scale = costmap.resolution if c.meter_scoring else 1.0
        # TrajectoryPlannerROS multiplies all three biases by the resolution with meter_scoring
        cost = (c.pdist_scale * scale * path_d + c.gdist_scale * scale * goal_d + c.occdist_scale * scale * occ
                + (0.3 * heading if c.heading_scoring else 0.0))
        # the first failing step decides which failure upstream reports
        first_bad = np.where(bad.any(1), np.argmax(bad, 1), S)
        if not c.simple_attractor:
            nopath_steps = ((pd >= impossible) | (gd >= impossible)) & checked
            first_np = np.where(nopath_steps.any(1), np.argmax(nopath_steps, 1), S)
        else:
            first_np = np.full(K, S)
        cost = np.where(first_np < S, -2.0, cost)
        cost = np.where(first_bad <= first_np, np.where(first_bad < S, -1.0, cost), cost)
        return cost

    def _heading_diff(self, costmap, x, y, th):
        """Angle between the heading and the direction to the farthest plan cell in view (approx.)."""
        if self.final_goal is None:
            return np.zeros_like(x)
        gx, gy = self.final_goal
        return np.abs(wrap_angle(np.arctan2(gy - y, gx - x) - th))

    def rollouts(self, costmap: Costmap2D, pose, vel, samples: np.ndarray, check_seen: bool = False) -> Rollouts:
        poses, steps, dt = simulate(self.config, pose, vel, samples)
        samples = np.asarray(samples, float).reshape(-1, 3)
        reverse = None
        if check_seen and not self.config.blind_reverse:
            # blind_reverse false: rollouts that back up are scored where unseen floor is lethal
            reverse = (samples[:, 0] < 0.0, self.seen_floor_costmap(costmap, pose))
        cost = self.score(costmap, poses, steps, dt, reverse)
        return Rollouts(samples, poses, steps, cost)

    def seen_floor_costmap(self, costmap: Costmap2D, pose) -> Costmap2D:
        """``costmap`` with every cell outside the seen floor lethal. The seen floor is
        ``self.seen`` (None: nothing) and the cells under the footprint now: the robot stands
        there, and the obstacle layer cleared the footprint at its last update, a few
        centimetres ago."""
        seen = np.zeros(costmap.data.shape, dtype=bool)
        if self.seen is not None and self.seen.shape == seen.shape:
            seen |= self.seen
        if len(self.footprint) >= 3:
            cols, rows = self.footprint_cells(costmap.info, pose)
            seen[rows, cols] = True
        out = Costmap2D(costmap.info, costmap.default_value)
        out.data = np.where(seen, costmap.data, np.uint8(LETHAL_OBSTACLE))
        return out

    # selection --------------------------------------------------------------------------------
    def velocity_window(self, pose, vel) -> Tuple[float, float, float, float]:
        c = self.config
        period = 1.0 / c.controller_frequency if c.dwa else c.sim_time
        max_vx = c.max_vel_x
        if self.final_goal is not None:
            max_vx = min(max_vx, math.hypot(self.final_goal[0] - pose[0], self.final_goal[1] - pose[1]) / c.sim_time)
        max_vx = max(min(max_vx, vel[0] + c.acc_lim_x * period), c.min_vel_x)
        min_vx = max(c.min_vel_x, vel[0] - c.acc_lim_x * period)
        max_vth = min(c.max_vel_theta, vel[2] + c.acc_lim_theta * period)
        min_vth = max(c.min_vel_theta, vel[2] - c.acc_lim_theta * period)
        return min_vx, max_vx, min_vth, max_vth

    def find_best(self, costmap: Costmap2D, pose, vel) -> Tuple[np.ndarray, float, Optional[Rollouts], int]:
        """(best sample (vx, vy, vθ), its cost, the rollouts, index); cost < 0 when nothing is legal.

        Upstream's order: sample, simulate and score every sample at once, pick the best forward
        (then strafing) sample, let an in-place rotation toward open space beat it, update the
        oscillation flags; with nothing legal, back up (escape)."""
        s = self.sample(pose, vel)
        ro = self.rollouts(costmap, pose, vel, s.samples, check_seen=True)
        best, best_cost = self._pick_forward(s, ro.cost)
        best, best_cost = self._pick_strafe(s, ro.cost, best, best_cost)
        best, best_cost = self._pick_rotation(costmap, s, ro, best, best_cost)
        x, y, th = pose
        if best >= 0 and best_cost >= 0:
            self._update_oscillation_flags(s.samples[best], x, y)
            self._reset_flags(x, y, th)
            return s.samples[best], best_cost, ro, best
        return self._escape(s, ro, x, y, th)

    def sample(self, pose, vel) -> Samples:
        """Upstream's samples within the velocity window: per vx the straight one, then the arcs;
        the strafes (holonomic only); the in-place rotations; last the escape (backing up)."""
        c = self.config
        min_vx, max_vx, min_vth, max_vth = self.velocity_window(pose, vel)
        nvx, nth = c.vx_samples, c.vtheta_samples
        dvx = (max_vx - min_vx) / (nvx - 1) if nvx > 1 else 0.0
        dvth = (max_vth - min_vth) / (nth - 1) if nth > 1 else 0.0
        vxs = min_vx + dvx * np.arange(nvx)
        fwd = np.zeros((0 if self.escaping else nvx * nth, 3))
        if not self.escaping:                    # upstream order: per vx straight first, then the arcs
            ths = min_vth + dvth * np.arange(nth - 1)
            fwd[:, 0] = np.repeat(vxs, nth)
            fwd[:, 2] = np.tile(np.concatenate([[0.0], ths]), nvx)
        n_fwd = len(fwd)
        strafe = c.strafe_samples if c.holonomic_robot and not self.escaping else []
        n_str = n_fwd + len(strafe)
        raw_th = min_vth + dvth * np.arange(nth)
        limited = np.where(raw_th > 0, np.maximum(raw_th, c.min_in_place_vel_theta),
                           np.minimum(raw_th, -c.min_in_place_vel_theta))
        n_rot = n_str + nth
        samples = np.zeros((n_rot + 1, 3))
        samples[:n_fwd] = fwd
        samples[n_fwd:n_str, 1] = strafe
        samples[n_str:n_rot, 2] = limited
        samples[n_rot, 0] = c.escape_vel
        return Samples(samples, n_fwd, n_str, raw_th, dvth)

    def _pick_forward(self, s: Samples, cost: np.ndarray) -> Tuple[int, float]:
        """(index, cost) of the cheapest legal forward sample; (-1, -1.0) if there is none."""
        if not s.n_fwd:
            return -1, -1.0
        # beyond upstream: samples that barely move (|vx| below trans_stopped_velocity, e.g. the
        # ±0.008 m/s that thesis's symmetric min/max_vel_x give) are no motion at all; letting them
        # win keeps the robot standing on a curving path forever (standing still has path
        # distance 0); without them the in-place rotations below can turn it toward the path
        legal = (cost[:s.n_fwd] >= 0) & (np.abs(s.samples[:s.n_fwd, 0]) >= self.config.trans_stopped_velocity)
        if not legal.any():
            return -1, -1.0
        best = int(np.argmin(np.where(legal, cost[:s.n_fwd], np.inf)))
        return best, float(cost[best])

    def _pick_strafe(self, s: Samples, cost: np.ndarray, best: int, best_cost: float) -> Tuple[int, float]:
        """Strafing (holonomic only), upstream's rules: as cheap, and not the stuck side."""
        for k in range(s.n_fwd, s.n_str):
            vy = s.samples[k, 1]
            if cost[k] >= 0 and (cost[k] <= best_cost or best_cost < 0):
                if (vy > 0 and not self.stuck_left_strafe) or (vy < 0 and not self.stuck_right_strafe):
                    best, best_cost = k, float(cost[k])
        return best, best_cost

    def _pick_rotation(self, costmap: Costmap2D, s: Samples, ro: Rollouts, best: int,
                       best_cost: float) -> Tuple[int, float]:
        """An in-place rotation toward open space: the legal one (not the stuck side, as cheap as
        the best so far unless that strafes) whose end pose looks heading_lookahead ahead onto
        the smallest goal distance."""
        c, samples, cost = self.config, s.samples, ro.cost
        n_rot = s.n_str + len(s.raw_th)
        heading_dist = math.inf
        # goal distance heading_lookahead ahead of each in-place rotation's end pose (inf off the map)
        rot = np.arange(s.n_str, n_rot)
        end = ro.poses[rot, ro.steps[rot] - 1]
        ac, ar, ain = costmap.world_to_map(end[:, 0] + c.heading_lookahead * np.cos(end[:, 2]),
                                           end[:, 1] + c.heading_lookahead * np.sin(end[:, 2]))
        aheads = (np.where(ain, self.goal_dist[np.where(ain, ar, 0), np.where(ain, ac, 0)], np.inf).tolist()
                  if self.goal_dist is not None else [math.inf] * len(rot))
        for i, k in enumerate(range(s.n_str, n_rot)):
            raw = s.raw_th[i]
            if not (cost[k] >= 0 and (cost[k] <= best_cost or best_cost < 0 or samples[best, 1] != 0.0)
                    and (raw > s.dvth or raw < -s.dvth)):
                continue
            ahead = aheads[i]
            if ahead == math.inf:
                continue
            if ahead < heading_dist:
                if raw < 0 and not self.stuck_left:
                    best, best_cost, heading_dist = k, float(cost[k]), ahead
                elif raw > 0 and not self.stuck_right:
                    best, best_cost, heading_dist = k, float(cost[k]), ahead
        return best, best_cost

    def _update_oscillation_flags(self, sample: np.ndarray, x: float, y: float) -> None:
        """Upstream's rotating/strafing and stuck flags for the chosen sample (moving
        oscillation_reset_dist away from (x, y) clears them again)."""
        # upstream: "not vx > 0", meant for in-place rotation and strafing; with a negative
        # min_vel_x (the thesis's -0.15) that also took reverse arcs for rotations and, as
        # each one moved the reset point along, kept the robot creeping backwards at the
        # slowest reverse sample with both rotations blocked (e2e_navigation, 2026-12-13)
        if sample[0] != 0.0:
            return
        if sample[2] < 0:
            if self.rotating_right:
                self.stuck_right = True
            self.rotating_left = True
        elif sample[2] > 0:
            if self.rotating_left:
                self.stuck_left = True
            self.rotating_right = True
        elif sample[1] > 0:
            if self.strafe_right:
                self.stuck_right_strafe = True
            self.strafe_left = True
        elif sample[1] < 0:
            if self.strafe_left:
                self.stuck_left_strafe = True
            self.strafe_right = True
        self.prev_xy = (x, y)

    def _escape(self, s: Samples, ro: Rollouts, x: float, y: float, th: float):
        """Nothing legal: back up slowly (escape mode until escape_reset_dist/theta away)."""
        c = self.config
        k = len(s.samples) - 1
        self._reset_flags(x, y, th, escape_check=False)
        if not self.escaping and ro.cost[k] > -2.0:
            self.escape_pose = (x, y, th)
            self.escaping = True
        if (math.hypot(x - self.escape_pose[0], y - self.escape_pose[1]) > c.escape_reset_dist
                or abs(float(wrap_angle(self.escape_pose[2] - th))) > c.escape_reset_theta):
            self.escaping = False
        # upstream backs up even into an obstacle (cost -1 -> 1); we refuse to drive into one
        return s.samples[k], float(ro.cost[k]), ro, k

    def _reset_flags(self, x, y, th, escape_check: bool = True) -> None:
        c = self.config
        if math.hypot(x - self.prev_xy[0], y - self.prev_xy[1]) > c.oscillation_reset_dist:
            self.reset_oscillation()
        if escape_check and (math.hypot(x - self.escape_pose[0], y - self.escape_pose[1]) > c.escape_reset_dist
                             or abs(float(wrap_angle(self.escape_pose[2] - th))) > c.escape_reset_theta):
            self.escaping = False

    def check_trajectory(self, costmap: Costmap2D, pose, vel, sample) -> bool:
        ro = self.rollouts(costmap, pose, vel, np.asarray(sample, float).reshape(1, 3))
        return bool(ro.cost[0] >= 0)

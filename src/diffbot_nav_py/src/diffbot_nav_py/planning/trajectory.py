"""base_local_planner's TrajectoryPlanner / TrajectoryPlannerROS (rollout and DWA), vectorised.

No ROS. Every (vx, vy, vθ) sample is forward-simulated at once as one numpy array of shape
(samples, steps), footprint outlines are looked up in the local costmap for all poses together,
and the scores follow upstream: pdist·(path distance at the end point) + gdist·(goal distance at
the end point) + occdist·(max footprint/cell cost along the way), path and goal distances coming
from 4-connected wavefronts on the local grid (MapGrid) — run on scipy's csgraph.
Selection reproduces upstream's order and tie-breaking (forward samples, then in-place rotations
chosen by the goal distance heading_lookahead ahead, then escape backwards), including the
oscillation flags (stuck_left/right, oscillation_reset_dist) and escape mode.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order

from ..costmap.costmap2d import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from ..costmap.collision import footprint_cost
from ..costmap.footprint import place, polygon_cells


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class TrajectoryPlannerConfig:
    """``~TrajectoryPlannerROS/`` parameters, runtime defaults (the .cfg values, applied upstream)."""

    acc_lim_x: float = 2.5                 # m/s²
    acc_lim_y: float = 2.5                 # m/s²
    acc_lim_theta: float = 3.2             # rad/s²
    max_vel_x: float = 0.55                # m/s
    min_vel_x: float = 0.0                 # m/s
    max_vel_y: float = 0.0                 # accepted (TrajectoryPlanner strafes only via y_vels)
    min_vel_y: float = 0.0
    max_vel_theta: float = 1.0             # rad/s
    min_vel_theta: float = -1.0            # rad/s
    min_in_place_vel_theta: float = 0.4    # rad/s
    escape_vel: float = -0.1               # m/s, backing up when nothing is legal
    holonomic_robot: bool = True           # must be false for a differential drive
    y_vels: str = "-0.3,-0.1,0.1,0.3"      # strafe samples (holonomic only)
    yaw_goal_tolerance: float = 0.05       # rad
    xy_goal_tolerance: float = 0.10        # m
    latch_xy_goal_tolerance: bool = False
    sim_time: float = 1.7                  # s
    sim_granularity: float = 0.025         # m between simulated poses
    angular_sim_granularity: float = 0.025  # rad between simulated poses
    vx_samples: int = 20
    vtheta_samples: int = 20
    controller_frequency: float = 20.0     # Hz (also looked up in move_base's namespace)
    meter_scoring: bool = False
    pdist_scale: float = 0.6               # path_distance_bias
    gdist_scale: float = 0.8               # goal_distance_bias
    occdist_scale: float = 0.01
    heading_lookahead: float = 0.325       # m
    heading_scoring: bool = False
    heading_scoring_timestep: float = 0.1  # s
    dwa: bool = False
    simple_attractor: bool = False
    oscillation_reset_dist: float = 0.05   # m
    escape_reset_dist: float = 0.10        # m
    escape_reset_theta: float = math.pi / 2  # rad
    prune_plan: bool = True
    trans_stopped_velocity: float = 0.01   # m/s ("stopped" at the goal)
    rot_stopped_velocity: float = 0.01     # rad/s
    publish_cost_grid_pc: bool = False     # accepted; the cost cloud is not published
    # extra (not upstream): path/goal wavefronts also avoid the global costmap's obstacles, so that
    # walls the sensor has not seen yet (a narrow Kinect) do not look passable to the local goal
    wavefront_global_obstacles: bool = False
    # extra (not upstream): "hops" (upstream's 4-connected distance to the local goal) or "plan"
    # (back to the nearest plan cell, then along the plan)
    goal_distance_metric: str = "hops"
    # extra (not upstream, default true = upstream): false refuses rollouts that back up (vx < 0,
    # escape included) with the footprint onto cells the local costmap's obstacle layer has never
    # observed. A forward-looking sensor (the Kinect) never sees behind the robot: with thesis's
    # negative min_vel_x upstream may choose to reverse metres into a wall it never saw. The
    # collision monitor's parameter of the same name does the same check on the commands.
    blind_reverse: bool = True

    def __post_init__(self) -> None:
        if self.vx_samples < 1 or self.vtheta_samples < 1:
            raise ValueError("vx_samples and vtheta_samples must be >= 1")
        if self.sim_time <= 0 or self.sim_granularity <= 0 or self.angular_sim_granularity <= 0:
            raise ValueError("sim_time, sim_granularity and angular_sim_granularity must be > 0")
        if self.max_vel_x < self.min_vel_x:
            raise ValueError(f"max_vel_x {self.max_vel_x} < min_vel_x {self.min_vel_x}")
        if self.max_vel_theta < self.min_vel_theta:
            raise ValueError(f"max_vel_theta {self.max_vel_theta} < min_vel_theta {self.min_vel_theta}")
        if self.goal_distance_metric not in ("hops", "plan"):
            raise ValueError(f"goal_distance_metric must be hops or plan, got {self.goal_distance_metric!r}")
        for name in ("acc_lim_x", "acc_lim_theta", "controller_frequency"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")

    @property
    def strafe_samples(self) -> List[float]:
        try:
            return [float(v) for v in self.y_vels.split(",") if v.strip()]
        except ValueError:
            raise ValueError(f"y_vels must be comma-separated numbers, got {self.y_vels!r}")


@dataclass
class Rollouts:
    """All simulated trajectories of one cycle."""

    samples: np.ndarray      # (K, 3) sampled vx, vy, vθ
    poses: np.ndarray        # (K, S, 3) x, y, yaw; steps beyond a sample's own count repeat its last
    steps: np.ndarray        # (K,) simulated steps per sample
    cost: np.ndarray         # (K,) >= 0 legal; -1 footprint hit / off map; -2 no path from there


@dataclass
class Command:
    ok: bool
    vx: float = 0.0
    vy: float = 0.0
    vtheta: float = 0.0
    local_plan: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    message: str = ""


class MapGrid:
    """Path / goal distance wavefronts over the local costmap (base_local_planner MapGrid)."""

    def __init__(self, goal_metric: str = "hops") -> None:
        self.shape: Optional[Tuple[int, int]] = None
        self.goal_metric = goal_metric

    _BASE: dict = {}

    @classmethod
    def _edges(cls, blocked: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(N, 4) neighbour indices (self where off the grid or blocked) of the 4-connected grid."""
        h, w = blocked.shape
        n = h * w
        if blocked.shape not in cls._BASE:
            idx = np.arange(n).reshape(h, w)
            nbs = []
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                r = np.arange(h)[:, None] + dr
                c = np.arange(w)[None, :] + dc
                ok = np.broadcast_to((r >= 0) & (r < h) & (c >= 0) & (c < w), (h, w))
                nb = np.clip(r, 0, h - 1) * w + np.clip(c, 0, w - 1)
                nbs.append(np.where(ok, nb, idx).ravel())
            if len(cls._BASE) > 4:
                cls._BASE.clear()
            base = np.stack(nbs, 1)
            # int32 for the graph, intp to gather with (numpy converts int32 indices each time)
            cls._BASE[blocked.shape] = (base.astype(np.int32), base.astype(np.intp),
                                        np.arange(n, dtype=np.int32)[:, None], idx)
        base, base_intp, self_idx, idx = cls._BASE[blocked.shape]
        return np.where(blocked.ravel()[base_intp], self_idx, base), idx

    @staticmethod
    def hop_distance(nb: np.ndarray, sources: np.ndarray, with_roots: bool = False):
        """Breadth-first hop counts from the nearest source (inf where not reached).

        scipy's C breadth-first search from a virtual node linked to every source gives the BFS
        tree; depths (and, with ``with_roots``, the source each cell descends from) come from
        pointer jumping over the predecessors (log2(depth) numpy passes).
        """
        n = nb.shape[0]
        sources = np.unique(sources).astype(np.int32)
        indices = np.concatenate([nb.ravel(), sources])
        indptr = np.concatenate([np.arange(0, 4 * n + 1, 4), [4 * n + sources.size]]).astype(np.int32)
        g = sp.csr_matrix((np.ones(indices.size), indices, indptr), shape=(n + 1, n + 1))
        order, pred = breadth_first_order(g, n, directed=True, return_predecessors=True)
        pred[sources] = sources                 # the sources are the roots (not the virtual node)
        anc = np.where(pred >= 0, pred, np.arange(n + 1))
        depth = (anc != np.arange(n + 1)).astype(np.int64)
        while True:
            nxt = anc[anc]
            if np.array_equal(nxt, anc):
                break
            depth = depth + depth[anc]
            anc = nxt
        reached = np.zeros(n + 1, dtype=bool)
        reached[order] = True
        dist = np.where(reached, depth, np.inf)[:n]
        return (dist, anc[:n]) if with_roots else dist

    def compute(self, costmap: Costmap2D, targets: np.ndarray,
                extra_blocked: Optional[np.ndarray] = None,
                arc: Optional[np.ndarray] = None, unblock=None) -> Tuple[np.ndarray, np.ndarray]:
        """(path distance, goal distance) grids [cells] for plan cells ``targets`` (M, 2) (row, col).

        4-connected wavefronts that do not enter obstacle cells (lethal, inscribed, unknown), as
        upstream's MapGrid; obstacle cells get obstacle_costs = cells, cells not reached
        unreachable = cells + 1 (upstream's values); the local goal is the last target.
        """
        data = costmap.data
        h, w = data.shape
        n = h * w
        blocked = (data == LETHAL_OBSTACLE) | (data == INSCRIBED_INFLATED_OBSTACLE) | (data == NO_INFORMATION)
        if extra_blocked is not None:
            blocked = blocked | extra_blocked
        if unblock is not None:       # (rows, cols) under the robot: it stands there, so it can leave
            blocked[unblock[0], unblock[1]] = False
        nb, _ = self._edges(blocked)
        flat = targets[:, 0] * w + targets[:, 1]
        unreached = np.where(blocked.ravel(), float(n), n + 1.0)
        path, roots = self.hop_distance(nb, flat, with_roots=True)
        if self.goal_metric == "plan" and arc is not None:
            # beyond upstream (4-connected hops to the local goal): hops back to the nearest plan
            # cell + the plan's remaining length from there [cells]. Following a curving or diagonal
            # plan is then progress (with hops it may not be, and thesis's pdist_scale 1.0 >
            # gdist_scale 0.8 keeps the robot standing on the plan); it still never crosses obstacles
            remaining = np.full(n, np.inf)
            remaining_per_cell = arc[-1] - arc                       # per target, in cells
            np.minimum.at(remaining, flat, remaining_per_cell)
            goal = path + np.where(np.isfinite(path), remaining[np.minimum(np.maximum(roots, 0), n - 1)], np.inf)
        else:
            goal = self.hop_distance(nb, flat[-1:])
        return (np.where(np.isfinite(path), path, unreached).reshape(h, w),
                np.where(np.isfinite(goal), goal, unreached).reshape(h, w))


def densify(plan_xy: np.ndarray, resolution: float) -> np.ndarray:
    """Insert points so that consecutive plan points are at most one resolution apart."""
    if len(plan_xy) < 2:
        return plan_xy
    seg = np.diff(plan_xy, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / resolution).astype(int))
    first = np.repeat(np.cumsum(n) - n, n)            # index of each segment's first point
    t = (np.arange(first.size) - first) / np.repeat(n, n)   # j / k for j = 0..k-1, as per segment
    base = np.repeat(plan_xy[:-1], n, axis=0)
    step = np.repeat(seg, n, axis=0)
    return np.vstack([base + t[:, None] * step, plan_xy[-1:]])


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
    def num_steps(self, samples: np.ndarray) -> np.ndarray:
        c = self.config
        dist = np.hypot(samples[:, 0], samples[:, 1]) * c.sim_time
        ang = np.abs(samples[:, 2]) * c.sim_time
        n = (np.maximum(dist / c.sim_granularity, ang / c.angular_sim_granularity) + 0.5).astype(int)
        return np.maximum(n, 1)

    def simulate(self, pose, vel, samples: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Poses (K, S, 3) evaluated at each step (upstream's order: check, then accelerate, move).

        Upstream's step loop, vectorised over the steps too: before a sample's velocity is
        reached it changes by exactly ±acc·dt per step, so the velocities are a running sum
        (np.add.accumulate adds in sequence, like the loop) until the first step that snaps to
        the sample; positions and yaw are running sums of the per-step increments (0 once a
        rollout has run its own step count). Same float operations in the same order as the
        loop: the poses are bit-identical to it (tested).
        """
        c = self.config
        samples = np.asarray(samples, dtype=float).reshape(-1, 3)
        steps = self.num_steps(samples)
        S = int(steps.max())
        dt = c.sim_time / steps
        K = len(samples)
        acc = np.array([c.acc_lim_x, c.acc_lim_y, c.acc_lim_theta])
        lim = acc[None, :] * dt[:, None]
        v0 = np.broadcast_to(np.asarray(vel, dtype=float), (K, 3))
        v = np.empty((3, K, S))                       # velocity used in step i, per component
        for j in range(3):
            s, lj = samples[:, j:j + 1], lim[:, j:j + 1]
            if np.all(s == v0[:, j:j + 1]):           # already there: the loop keeps it
                v[j] = s
                continue
            run = np.empty((K, S + 1))                # v0, v0 ± lim, (v0 ± lim) ± lim, ...
            run[:, 0] = v0[:, j]
            run[:, 1:] = np.sign(s - v0[:, j:j + 1]) * lj
            np.add.accumulate(run, axis=1, out=run)
            snapped = np.abs(s - run[:, :S]) < lj
            np.logical_or.accumulate(snapped, axis=1, out=snapped)
            np.copyto(v[j], np.where(snapped, s, run[:, 1:]))
        v = np.moveaxis(v, 0, -1)
        active = np.arange(S)[None, :] < steps[:, None]
        dtc = dt[:, None]
        poses = np.empty((K, S, 3))
        th = poses[..., 2]
        th[:, 0] = float(pose[2])
        th[:, 1:] = np.where(active, v[..., 2] * dtc, 0.0)[:, :-1]
        np.add.accumulate(th, axis=1, out=th)
        # without sideways velocity (any differential drive) vy·cos(π/2 + θ) is ±0 and adding
        # it changes nothing: skip those two trigonometric passes
        strafe = bool(np.any(v[..., 1] != 0.0))
        for j, trig in enumerate((np.cos, np.sin)):
            step = v[..., 0] * trig(th)
            if strafe:
                step = step + v[..., 1] * trig(math.pi / 2 + th)
            out = poses[..., j]
            out[:, 0] = float(pose[j])
            out[:, 1:] = np.where(active, step * dtc, 0.0)[:, :-1]
            np.add.accumulate(out, axis=1, out=out)
        return poses, steps, dt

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
        return np.abs(wrap(np.arctan2(gy - y, gx - x) - th))

    def rollouts(self, costmap: Costmap2D, pose, vel, samples: np.ndarray, check_seen: bool = False) -> Rollouts:
        poses, steps, dt = self.simulate(pose, vel, samples)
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
        """(best sample (vx, vy, vθ), its cost, the rollouts, index); cost < 0 when nothing is legal."""
        c = self.config
        x, y, th = pose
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
        ro = self.rollouts(costmap, pose, vel, samples, check_seen=True)
        cost = ro.cost
        best, best_cost = -1, -1.0
        if n_fwd:
            # beyond upstream: samples that barely move (|vx| below trans_stopped_velocity, e.g. the
            # ±0.008 m/s that thesis's symmetric min/max_vel_x give) are no motion at all; letting them
            # win keeps the robot standing on a curving path forever (standing still has path
            # distance 0); without them the in-place rotations below can turn it toward the path
            legal = (cost[:n_fwd] >= 0) & (np.abs(samples[:n_fwd, 0]) >= c.trans_stopped_velocity)
            if legal.any():
                best = int(np.argmin(np.where(legal, cost[:n_fwd], np.inf)))
                best_cost = float(cost[best])
        for k in range(n_fwd, n_str):            # strafing (holonomic only), upstream's rules
            vy = samples[k, 1]
            if cost[k] >= 0 and (cost[k] <= best_cost or best_cost < 0):
                if (vy > 0 and not self.stuck_left_strafe) or (vy < 0 and not self.stuck_right_strafe):
                    best, best_cost = k, float(cost[k])
        heading_dist = math.inf
        # goal distance heading_lookahead ahead of each in-place rotation's end pose (inf off the map)
        rot = np.arange(n_str, n_rot)
        end = ro.poses[rot, ro.steps[rot] - 1]
        ac, ar, ain = costmap.world_to_map(end[:, 0] + c.heading_lookahead * np.cos(end[:, 2]),
                                           end[:, 1] + c.heading_lookahead * np.sin(end[:, 2]))
        aheads = (np.where(ain, self.goal_dist[np.where(ain, ar, 0), np.where(ain, ac, 0)], np.inf).tolist()
                  if self.goal_dist is not None else [math.inf] * len(rot))
        for i, k in enumerate(range(n_str, n_rot)):   # in-place rotations toward open space
            raw = raw_th[i]
            if not (cost[k] >= 0 and (cost[k] <= best_cost or best_cost < 0 or samples[best, 1] != 0.0)
                    and (raw > dvth or raw < -dvth)):
                continue
            ahead = aheads[i]
            if ahead == math.inf:
                continue
            if ahead < heading_dist:
                if raw < 0 and not self.stuck_left:
                    best, best_cost, heading_dist = k, float(cost[k]), ahead
                elif raw > 0 and not self.stuck_right:
                    best, best_cost, heading_dist = k, float(cost[k]), ahead
        if best >= 0 and best_cost >= 0:
            s = samples[best]
            # upstream: "not vx > 0", meant for in-place rotation and strafing; with a negative
            # min_vel_x (the thesis's -0.15) that also took reverse arcs for rotations and, as
            # each one moved the reset point along, kept the robot creeping backwards at the
            # slowest reverse sample with both rotations blocked (e2e_navigation, 2026-12-13)
            if s[0] == 0.0:
                if s[2] < 0:
                    if self.rotating_right:
                        self.stuck_right = True
                    self.rotating_left = True
                elif s[2] > 0:
                    if self.rotating_left:
                        self.stuck_left = True
                    self.rotating_right = True
                elif s[1] > 0:
                    if self.strafe_right:
                        self.stuck_right_strafe = True
                    self.strafe_left = True
                elif s[1] < 0:
                    if self.strafe_left:
                        self.stuck_left_strafe = True
                    self.strafe_right = True
                self.prev_xy = (x, y)
            self._reset_flags(x, y, th)
            return s, best_cost, ro, best
        # nothing legal: back up slowly (escape)
        k = len(samples) - 1
        self._reset_flags(x, y, th, escape_check=False)
        if not self.escaping and cost[k] > -2.0:
            self.escape_pose = (x, y, th)
            self.escaping = True
        if (math.hypot(x - self.escape_pose[0], y - self.escape_pose[1]) > c.escape_reset_dist
                or abs(float(wrap(self.escape_pose[2] - th))) > c.escape_reset_theta):
            self.escaping = False
        # upstream backs up even into an obstacle (cost -1 -> 1); we refuse to drive into one
        return samples[k], float(cost[k]), ro, k

    def _reset_flags(self, x, y, th, escape_check: bool = True) -> None:
        c = self.config
        if math.hypot(x - self.prev_xy[0], y - self.prev_xy[1]) > c.oscillation_reset_dist:
            self.reset_oscillation()
        if escape_check and (math.hypot(x - self.escape_pose[0], y - self.escape_pose[1]) > c.escape_reset_dist
                             or abs(float(wrap(self.escape_pose[2] - th))) > c.escape_reset_theta):
            self.escaping = False

    def check_trajectory(self, costmap: Costmap2D, pose, vel, sample) -> bool:
        ro = self.rollouts(costmap, pose, vel, np.asarray(sample, float).reshape(1, 3))
        return bool(ro.cost[0] >= 0)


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
        cx, cy = info.cell_to_world(np.arange(info.width), np.arange(info.height))
        lx, ly = np.meshgrid(cx, cy)
        tx, ty, tyaw = global_to_local           # local = T(global)  ->  global = T^-1(local)
        c, s = math.cos(tyaw), math.sin(tyaw)
        gx = c * (lx - tx) + s * (ly - ty)
        gy = -s * (lx - tx) + c * (ly - ty)
        cost = global_costmap.cost_at(gx, gy, outside=0)
        blocked = (cost == LETHAL_OBSTACLE) | (cost == INSCRIBED_INFLATED_OBSTACLE)
        if pose is not None and len(self.planner.footprint) >= 3:
            cols, rows = self.planner.footprint_cells(info, pose)
            blocked[rows, cols] = False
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
        local = np.column_stack([tx + cs * px - sn * py, ty + sn * px + cs * py, wrap(self.plan[:, 2] + tyaw)])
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
            angle = float(wrap(goal[2] - pose[2]))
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
        """A copy of the costmap where lethal cells under the robot's footprint *now* count as
        inscribed: the obstacle layer clears the footprint at the pose of its last update, and a
        robot that moved since (or stands flush against an obstacle) must still be allowed to
        move away; moves into the obstacle still hit the lethal cells beyond the footprint."""
        if len(self.planner.footprint) < 3:
            return costmap
        cols, rows = self.planner.footprint_cells(costmap.info, pose)
        under = costmap.data[rows, cols]
        if not np.any((under == LETHAL_OBSTACLE) | (under == NO_INFORMATION)):
            return costmap
        out = Costmap2D(costmap.info, costmap.default_value)
        out.data = costmap.data.copy()
        hit = (under == LETHAL_OBSTACLE) | (under == NO_INFORMATION)
        out.data[rows[hit], cols[hit]] = INSCRIBED_INFLATED_OBSTACLE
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
        diff = float(wrap(goal_yaw - pose[2]))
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
